"""``towfleet agent --transport mqtt``: the broker and VDA 5050 options, and the client."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from cli.errors import CliError
from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec
from protocol.vda5050.broker import Broker, BrokerUrlError
from protocol.vda5050.topics import DEFAULT_MANUFACTURER, TopicError, VdaNamespace, check_level
from robot_agent.link_client import LinkHandler
from robot_agent.transport import TransportFactory
from robot_agent.vda5050_client import VdaClientSettings, VdaLinkClient


def add_vda_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--broker",
        metavar="URL",
        default=os.environ.get("TOWFLEET_MQTT_URL"),
        help="MQTT broker, mqtt://[USER@]HOST:PORT or mqtts:// for TLS (default: "
        "$TOWFLEET_MQTT_URL); the password comes from $TOWFLEET_MQTT_PASSWORD",
    )
    parser.add_argument("--mqtt-ca-file", type=Path, metavar="PEM", help="CA of the broker's TLS")
    parser.add_argument("--mqtt-cert-file", type=Path, metavar="PEM", help="client certificate")
    parser.add_argument("--mqtt-key-file", type=Path, metavar="PEM", help="its private key")
    parser.add_argument("--vda-interface", default="uagv", help="topic interface (default uagv)")
    parser.add_argument(
        "--vda-manufacturer",
        default=DEFAULT_MANUFACTURER,
        help=f"topic manufacturer (default {DEFAULT_MANUFACTURER})",
    )
    parser.add_argument(
        "--vda-version",
        default="2.1.0",
        help="header version written (default 2.1.0; a 2.0-only master may need 2.0.0)",
    )
    parser.add_argument(
        "--vda-state-hz", type=float, default=1.0, metavar="HZ",
        help="VDA 5050 state messages per second without changes (default 1)",
    )  # fmt: skip


def vda_link(args: argparse.Namespace) -> tuple[Broker, VdaClientSettings]:
    """The broker and VDA 5050 settings of ``--transport mqtt``; CliError names the option."""
    try:
        broker = Broker.from_url(
            args.broker,
            ca_file=args.mqtt_ca_file,
            cert_file=args.mqtt_cert_file,
            key_file=args.mqtt_key_file,
            password=os.environ.get("TOWFLEET_MQTT_PASSWORD"),
        )
    except BrokerUrlError as exc:
        raise CliError(f"--broker: {exc}") from exc
    try:
        namespace = VdaNamespace(interface=args.vda_interface)
        check_level(args.vda_manufacturer, "--vda-manufacturer")
    except TopicError as exc:
        raise CliError(str(exc)) from exc
    if not args.vda_version.startswith("2.") or args.vda_state_hz <= 0:
        raise CliError("--vda-version must be 2.x.y and --vda-state-hz positive")
    settings = VdaClientSettings(
        namespace=namespace,
        manufacturer=args.vda_manufacturer,
        version=args.vda_version,
        state_rate_hz=args.vda_state_hz,
    )
    return broker, settings


def vda_transport(
    robot_id: str,
    link: tuple[Broker, VdaClientSettings],
    hospital: HospitalMap,
    spec: RobotSpec,
) -> TransportFactory:
    """The ``RobotAgent`` transport factory for ``--transport mqtt``."""
    broker, settings = link

    def make(handler: LinkHandler) -> VdaLinkClient:
        return VdaLinkClient(
            broker, robot_id, handler, hospital=hospital, spec=spec, settings=settings
        )

    return make
