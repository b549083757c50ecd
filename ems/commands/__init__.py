"""The bodies of the ``ems`` subcommands, one module each; ``ems.cli`` holds the parser and dispatches.

``arguments`` has what they share: the option types of the parser, ``--option`` and ``--step`` checks,
and the two errors that ``ems.cli.main`` turns into one line on stderr (``UsageError``: exit 2,
``SolverError``: exit 1).
"""
