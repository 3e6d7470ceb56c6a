"""Command-line interface: one module per subcommand (``add_args``, ``run``)."""
