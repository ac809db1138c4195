"""``towfleet`` subcommands of the dashboard."""
