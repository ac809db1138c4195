"""Record every message on a topic tree of the local Mosquitto (paho-mqtt in a thread)."""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import paho.mqtt.client as mqtt


class Sniffer:
    """``with Sniffer("tf-1234/#") as s: ...``; ``s.messages`` holds (topic, object, retained)."""

    def __init__(self, pattern: str, host: str = "127.0.0.1", port: int = 1883) -> None:
        self.pattern = pattern
        self.messages: list[tuple[str, Any, bool]] = []
        self._lock = threading.Lock()
        self._client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
        self._client.on_message = self._on_message
        self._subscribed = threading.Event()
        self._client.on_subscribe = lambda *a: self._subscribed.set()
        self._client.connect(host, port)
        self._client.subscribe(pattern, qos=1)
        self._client.loop_start()
        if not self._subscribed.wait(10):
            raise RuntimeError(f"could not subscribe to {pattern} on {host}:{port}")

    def _on_message(self, _c: Any, _u: Any, message: mqtt.MQTTMessage) -> None:
        try:
            body = json.loads(message.payload) if message.payload else None
        except ValueError:
            body = message.payload
        with self._lock:
            self.messages.append((message.topic, body, bool(message.retain)))

    def of(self, suffix: str) -> list[Any]:
        with self._lock:
            return [b for t, b, _ in self.messages if t.endswith("/" + suffix)]

    def wait_for(self, what: str, check: Any, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if check():
                return
            time.sleep(0.1)
        raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")

    def close(self) -> None:
        self._client.loop_stop()
        self._client.disconnect()

    def __enter__(self) -> Sniffer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def retained(pattern: str, timeout_s: float = 2.0) -> list[tuple[str, Any, bool]]:
    """The retained messages under ``pattern`` right now (a fresh subscriber's first delivery)."""
    with Sniffer(pattern) as s:
        time.sleep(timeout_s)
        return [m for m in s.messages if m[2]]


def clear_retained(topics: list[str]) -> None:
    client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2)
    client.connect("127.0.0.1", 1883)
    client.loop_start()
    for topic in topics:
        client.publish(topic, b"", qos=1, retain=True).wait_for_publish(5)
    client.loop_stop()
    client.disconnect()
