"""`towfleet serve`, `towfleet tokens`, `towfleet bench api`."""
