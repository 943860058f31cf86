"""The Meshcat server listens on localhost unless told otherwise (issue 14 §4)."""

import ipaddress
from pathlib import Path

from beobot_drake.cli import _build_parser
from beobot_drake.meshcat_server import start_meshcat


def _listening_addresses(port: int) -> set[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """Local addresses of the TCP sockets listening on ``port`` (Linux /proc/net/tcp*)."""
    found = set()
    for name, width in (("tcp", 4), ("tcp6", 16)):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state != "0A" or int(hex_port, 16) != port:  # 0A: LISTEN
                continue
            raw = bytes.fromhex(address)
            # The kernel prints each 32-bit word in host (little-endian) order.
            words = b"".join(raw[i:i + 4][::-1] for i in range(0, width, 4))
            found.add(ipaddress.ip_address(words))
    return found


def test_meshcat_listens_on_localhost_only_by_default():
    meshcat = start_meshcat()
    addresses = _listening_addresses(meshcat.port())
    assert addresses and all(a.is_loopback for a in addresses), addresses
    assert meshcat.web_url().startswith("http://localhost:")


def test_another_host_only_when_asked():
    meshcat = start_meshcat("0.0.0.0")
    assert ipaddress.ip_address("0.0.0.0") in _listening_addresses(meshcat.port())
    parser = _build_parser()
    assert parser.parse_args(["simulate"]).meshcat_host == "localhost"
    assert parser.parse_args(["simulate", "--meshcat-host", "0.0.0.0"]).meshcat_host == "0.0.0.0"
