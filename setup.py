"""ament_python set-up of the dobhsmic package (colcon and pip both use it)."""

from glob import glob
import os

from setuptools import setup

PACKAGE = 'dobhsmic'


def tree(directory):
    """Return data_files entries that install ``directory`` into share/dobhsmic keeping paths."""
    entries = {}
    for path in glob(os.path.join(directory, '**', '*'), recursive=True):
        if os.path.isfile(path):
            target = os.path.join('share', PACKAGE, os.path.dirname(path))
            entries.setdefault(target, []).append(path)
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[
        'dobhsmic', 'dobhsmic.core', 'dobhsmic.core.identification', 'dobhsmic.nodes',
        'dobhsmic.tools', 'sim_bridge', 'sim_experiments', 'sim_experiments.report',
    ],
    package_data={'dobhsmic': ['py.typed', 'nodes/*_parameters.yaml'],
                  'sim_bridge': ['py.typed', '*_parameters.yaml'],
                  'sim_experiments': ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ] + tree('config') + tree('description'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='dobhsmic developers',
    maintainer_email='dobhsmic@example.com',
    description='Sensorless constant contact-force control (momentum observer + HSMIC).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'servo_bridge = sim_bridge.entry:servo_bridge',
            'disturbance_observer = dobhsmic.nodes.entry:disturbance_observer',
            'hsmic_controller = dobhsmic.nodes.entry:hsmic_controller',
            'dobhsmic_container = dobhsmic.nodes.entry:container',
            'dobhsmic = sim_experiments.entry:main',
        ],
    },
)
