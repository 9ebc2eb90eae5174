"""The ``pneuma`` command line: ``main.py`` dispatches to one ``*_cmd`` module per subcommand, and
what two subcommands share is in ``common.py`` (no subcommand imports another's module)."""
