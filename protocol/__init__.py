"""What crosses process boundaries: map schema, robot description, agent-link messages."""
