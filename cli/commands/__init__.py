"""The ``towfleet`` subcommands, one module each (benchmarks are ``cli.bench``).

Each module exposes ``configure(parser)`` and sets ``run`` with
``parser.set_defaults(run=...)``; see ``cli.main``. Shared options are
``cli.options``; library code raises its own ``TowFleetError`` and only
``cli.main`` turns it into an exit status.
"""
