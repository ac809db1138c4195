"""Several ``towfleet serve`` replicas on one PostgreSQL database (docs/deployment.md).

``replica.Replica``: the leader lock, liveness, LISTEN/NOTIFY; ``links``: agent links
held by another replica.
"""
