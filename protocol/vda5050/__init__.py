"""VDA 5050 2.1 over MQTT: messages, topics, and the mapping to TowFleet's agent link.

``messages`` (pydantic models of the standard's JSON), ``topics`` (topic names and
header ids), ``actions`` (the action types TowFleet speaks), ``orders`` (TowFleet
orders as VDA orders and back), ``vehicle_view`` (the vehicle's state from its
mission events), ``tracking`` (the dispatcher's events from a vehicle's states),
``factsheet``, and ``broker`` (broker URLs). docs/vda5050.md describes the wire.
"""
