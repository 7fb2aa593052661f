<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for dobhsmic across hosts (and any lossy link).

  Enable it in every shell that starts a node or a recorder (Fast DDS 2.x, ROS 2 Jazzy, and
  3.x read one of the two variables):

    export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/dobhsmic/config/fastdds_multihost.xml
    export FASTDDS_DEFAULT_PROFILES_FILE=$FASTRTPS_DEFAULT_PROFILES_FILE

  It changes only the defaults of reliable writers (the nodes' outputs: commands, ~/state,
  estimates, joint states); the QoS the nodes ask for (reliability, history, durability)
  still comes from the nodes (RMW_FASTRTPS_USE_QOS_FROM_XML stays unset).

  - heartbeatPeriod 20 ms (Fast DDS default: 3 s; heartbeats piggybacked on the data come
    about every 100 ms at 1 kHz): a reliable reader learns of a lost sample and asks for it
    again from the writer's next heartbeat. Measured through the netns relay (5 ms, 1 % loss,
    a 1 kHz reliable stream, writer history 100): with Fast DDS's defaults each lost datagram
    stalled the reader for 101 ms and 5-274 of 5000 samples never arrived (the writer had
    dropped them from its history by then); with this profile 5000 of 5000 arrived, longest
    gap 50 ms. A recorder on another host loses nothing to a lossy link.
  - max_blocking_time 5 ms (default 100 ms): the longest a publish() may wait for room in a
    full writer history; a 1 kHz loop must never wait 100 ms inside a publish.

  docs/REALTIME.md ("Across hosts") has the figures; test/test_netns_hosts.py runs with it.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="dobhsmic_writer" is_default_profile="true">
    <qos>
      <reliability>
        <max_blocking_time>
          <sec>0</sec>
          <nanosec>5000000</nanosec>
        </max_blocking_time>
      </reliability>
    </qos>
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
