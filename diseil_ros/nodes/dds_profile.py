"""The Fast DDS profile for a node graph split across hosts (``diseil dds-profile``).

It is the shipped loopback profile (``config/fastdds_profile.xml``: one UDPv4 transport, no
shared memory, no data sharing, 0.5 s announcements, a 5 s lease) with the host's own
address in place of 127.0.0.1, so its sockets bind that address alone, and every host of the
graph as an initial peer: discovery is unicast to the named hosts, and nothing is sent to
a multicast group. Every host runs its nodes with

    FASTRTPS_DEFAULT_PROFILES_FILE=<this host's profile>
    ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT   (any other range makes rmw_fastrtps
                                                    replace the profile's transport)
    ROS_DOMAIN_ID=<one id, the same on every host>
"""
from __future__ import annotations

import ipaddress
import xml.etree.ElementTree as ET
from collections.abc import Sequence

from diseil_ros.config import ConfigError
from diseil_ros.nodes.workarounds.discovery import FASTDDS_PROFILE

NS = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
TRANSPORT_ID = "diseil_ros_hosts"


def _addresses(this_host: str, hosts: Sequence[str]) -> list[str]:
    every = list(dict.fromkeys([this_host, *hosts]))  # this host first, each host once
    for address in every:
        try:
            if ipaddress.ip_address(address).version != 4:
                raise ValueError
        except ValueError:
            raise ConfigError(f"{address!r} is not an IPv4 address (the profile's transport is "
                              "UDPv4)") from None
    return every


def _locators(parent: ET.Element, addresses: Sequence[str]) -> None:
    for child in list(parent):
        parent.remove(child)
    for address in addresses:
        locator = ET.SubElement(parent, f"{{{NS}}}locator")
        ET.SubElement(ET.SubElement(locator, f"{{{NS}}}udpv4"), f"{{{NS}}}address").text = address


def hosts_profile(this_host: str, hosts: Sequence[str]) -> str:
    """The profile XML for ``this_host`` in a graph on ``hosts`` (this one may be among them)."""
    from diseil_ros.paths import config_dir

    every = _addresses(this_host, hosts)
    ET.register_namespace("", NS)
    root = ET.parse(config_dir() / FASTDDS_PROFILE).getroot()

    def one(path: str) -> ET.Element:
        found = root.find(path.replace("{}", f"{{{NS}}}"))
        assert found is not None, f"{FASTDDS_PROFILE} has no {path}"
        return found

    one("{}transport_descriptors/{}transport_descriptor/{}transport_id").text = TRANSPORT_ID
    whitelist = one("{}transport_descriptors/{}transport_descriptor/{}interfaceWhiteList")
    for locator in list(whitelist):  # a whitelist names bare addresses, not locators
        whitelist.remove(locator)
    ET.SubElement(whitelist, f"{{{NS}}}address").text = this_host
    one("{}participant/{}rtps/{}userTransports/{}transport_id").text = TRANSPORT_ID
    _locators(one("{}participant/{}rtps/{}builtin/{}metatrafficUnicastLocatorList"), [this_host])
    _locators(one("{}participant/{}rtps/{}builtin/{}initialPeersList"), every)
    ET.indent(root)
    header = (f"<!-- diseil_ros nodes on {this_host}, in a graph on {', '.join(every)} "
              f"(diseil dds-profile; see diseil_ros/nodes/dds_profile.py) -->\n")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + header
            + ET.tostring(root, encoding="unicode") + "\n")
