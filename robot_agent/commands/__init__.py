"""``towfleet`` subcommands that drive the robot agent (each exposes ``configure(parser)``)."""
