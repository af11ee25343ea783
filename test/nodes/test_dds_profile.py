"""`diseil dds-profile`: the shipped profile with the host's address and every host as a peer."""
import xml.etree.ElementTree as ET

import pytest

from diseil_ros.cli import main
from diseil_ros.nodes.dds_profile import NS, hosts_profile


def _texts(root: ET.Element, path: str) -> list[str]:
    return [e.text or "" for e in root.iterfind(path.replace("{}", f"{{{NS}}}"))]


def test_the_profile_binds_this_host_and_names_every_host_as_a_peer():
    root = ET.fromstring(hosts_profile("10.0.0.2", ["10.0.0.1", "10.0.0.2", "10.0.0.1"]))
    assert _texts(root, ".//{}interfaceWhiteList/{}address") == ["10.0.0.2"]
    assert _texts(root, ".//{}metatrafficUnicastLocatorList//{}address") == ["10.0.0.2"]
    assert _texts(root, ".//{}initialPeersList//{}address") == ["10.0.0.2", "10.0.0.1"]
    assert _texts(root, ".//{}useBuiltinTransports") == ["false"]  # no shared memory
    assert _texts(root, ".//{}data_sharing/{}kind") == ["OFF", "OFF"]
    assert _texts(root, ".//{}maxInitialPeersRange") == ["64"]
    assert "127.0.0.1" not in ET.tostring(root, encoding="unicode")


def test_the_command_writes_it_and_rejects_what_is_not_an_ipv4_address(tmp_path, capsys):
    out = tmp_path / "lan.xml"
    assert main(["dds-profile", "--host", "10.0.0.1", "--hosts", "10.0.0.1,10.0.0.2",
                 "--out", str(out)]) == 0
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT" in capsys.readouterr().out
    assert ET.parse(out).getroot().tag == f"{{{NS}}}profiles"
    for bad in ("gpu-box", "::1", "10.0.0.300"):
        assert main(["dds-profile", "--host", bad, "--hosts", "10.0.0.1"]) == 2
        assert "is not an IPv4 address" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["dds-profile", "--hosts", "10.0.0.1"])  # --host is required
