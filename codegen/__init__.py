"""The irb140_fast compiler: robot chain → sympy programs → C sources (see ``emit``)."""

GENERATOR_VERSION = "0.1.0"
