"""``towfleet`` subcommands that drive the simulator (snapshot, bench render, ...).

Each module exposes ``configure(parser)`` and sets ``run`` with
``parser.set_defaults(run=...)``; see ``cli.main``.
"""
