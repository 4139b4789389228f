"""The `dsm-jax` command line: the parser, and one module per command."""
