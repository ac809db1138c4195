"""The simulated world around whole rides: chairs at pickups, one ride, many rides, a fleet;
and the scripted fake robot that stands in for an agent on the link.

May import ``robot_agent`` (the agent under test) and ``routing`` /
``routing.orders`` (routes become orders exactly as the dispatcher builds
them); the agent never imports this package.
"""
