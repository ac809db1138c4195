"""``towfleet demo``: the whole product on one machine, the way it is deployed.

The dispatcher, one agent per simulated robot and the dashboard each run as
their own ``towfleet`` process (``serve``, ``agent``, ``dashboard``) and talk over
loopback exactly as the containers of docker-compose.yml do; this package only
provisions tokens, starts and watches those processes, stops them in order, and
can request rides now and then so the floor is alive.
"""
