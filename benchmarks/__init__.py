"""The benchmark suite behind ``irb140-bench`` (installed as ``irb140_fast.benchmarks``).

One module per job: :mod:`.cli` runs the stages and prints the table, :mod:`.timing` holds
the measurement records and timing loops, :mod:`.report` the table and JSON document,
:mod:`.c_loop` times kernels in C (``harness/bench_harness.c``), :mod:`.pinocchio` times
Pinocchio from Python and in C++ (``harness/bench_pinocchio.cpp``), :mod:`.scenario` is the
paper's tracking run, :mod:`.naive` the naive symbolic path (expanded closed forms; needs
sympy) and :mod:`.naive_stage` its measurements; :mod:`.readme_section` renders the README's
table from one run's JSON. Runs from a checkout write their JSON under ``benchmarks/results/``.
"""
