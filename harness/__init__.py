"""The simulated world around whole rides: chairs at pickups, one ride, many rides, a fleet.

May import ``robot_agent`` (the agent under test) and ``routing`` /
``routing.orders`` (routes become orders exactly as the dispatcher builds
them); the agent never imports this package.
"""
