"""The paper study on top of the simulator: tables (``tables``), figures (``plots``,
``task_plots``) and the whole run with summary.md / summary.json (``run``, the
``irb140-fast paper`` command). Import the modules themselves: this package imports nothing,
so the scenarios can use its tables and figures without a cycle."""
