"""sracomp's benchmarks, run from the repository's root as modules
(``python -m benchmarks.GROUP.NAME``): ``timing`` (speeds, measured side by side in one run),
``experiments`` (batches of runs whose numbers the docs cite), ``robustness`` (the
fault-injection campaign), ``integration`` (whole ROS loops); :mod:`benchmarks.common` holds
what they share."""
