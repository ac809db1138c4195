"""The dispatcher's services: rides, robots, assignment, charging, agent link, events, audit."""
