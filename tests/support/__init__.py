"""What the tests share: independent oracles, reference robots, tolerances, data paths and the
verification figures printed at the end of the run. Imported as ``support.<module>`` (pytest puts
``tests/`` on ``sys.path``, see ``[tool.pytest.ini_options]``)."""
