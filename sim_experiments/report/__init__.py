"""``dobhsmic report``: the paper's experiments 1-4 for several seeds -> ``docs/RESULTS.md``.

Every run is in-process (:func:`sim_experiments.runner.run_experiment`) on the ``paper_like``
profile of the scenario files, with the contract's timing (DESIGN.md section 5) and metrics
(section 9); nothing here changes the profile, the window or the filter. Jobs run in a pool
of ``workers`` processes (2 by default). For each gain set reported (``paper`` always, and
``sim_tuned`` when ``config/gain_sets/sim_tuned.yaml`` exists):

- exp1 (observer only), one job per seed running every observer variant
  (:func:`.rows.exp1_variants`: ``paper`` = the paper's K_I without compensation, the
  variants of exp1.yaml ``report.observer_variants`` such as the free-space calibration,
  and the K_I of other gain sets); the free-space calibration run is made once per seed and shared;
- exp2 (sensor-fed HSMIC) at each desired force of the scenario's ``report`` section;
- exp3 (observer-fed HSMIC and the ordinary impedance controller) at each desired force;
- exp4: planning run, iterative compensation (``compensation.iterations``), HSMIC with the
  final table, the impedance controller with the same table, and the planned trajectory run
  without a force controller (paper Fig. 13 a).

Experiments 2-4 are reported per *row* (:func:`.rows.report_rows`): one row per gain set as
it is (the paper set always as-is), and for exp3 and exp4 the row ``<set>_calibrated`` of every
non-paper set, whose observer loads the sensor-free free-space calibration
(``observer.free_space_calibration``; docs/results_notes.md). Every table names its row.

RESULTS.md holds tables in the layout of the paper's Tables 3-6 with the paper's numbers
beside ours (mean and worst over seeds), the naive ``J^-T tau`` estimate and the impedance
baseline in the same tables, the issue's targets with PASS/MISS and the measured figure, and
figures like the paper's Figs. 7, 8, 10 and 13 under ``docs/figures/``, and the
hand-maintained reasons for the misses from ``docs/results_notes.md``.

``--quick`` shortens every motion to 50 mm with a 1 s engage delay, 1.5 s ramp and a window
from 3 s, and uses 2 compensation iterations: a smoke test of the pipeline whose numbers are
NOT the contract (RESULTS.md says so in its first line).

Modules: :mod:`.run` (the job list, the process pool, RESULTS.md), :mod:`.jobs` (what a
worker runs), :mod:`.rows` (the reported rows), :mod:`.markdown` with :mod:`.targets`,
:mod:`.exp1` and :mod:`.tables` (the text), :mod:`.figures`, :mod:`.paper` (the paper's
numbers and the targets) and :mod:`.stats` (mean/worst over seeds).
"""
