"""The node's own log, as a user gets it: the default bag folder, rosbag2's metadata, and
every message of every topic byte for byte what an independent CDR writer produces."""
from __future__ import annotations

import pytest
import yaml

from ros_harness import NodeProcess, Probe

pytestmark = pytest.mark.ros


def test_default_log_is_a_rosbag2_folder_with_exact_cdr_on_every_topic(ros_env, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import Float64

    from harvester_sim.cli.main import main
    from harvester_sim.logs import read_log
    from test_logs import check_bag_metadata

    node = NodeProcess(ros_env, {"model": "both", "real_time_factor": 0.0,
                                 "sample_rate": 70.0}, tmp_path)
    probe = None
    try:
        node.wait_started()
        probe = Probe(ros_env)
        volts = probe.record(Float64, "/nrom/voltage")
        probe.spin_until(lambda: len(volts) > 20, 30, "/nrom/voltage")
        client = probe.parameters()
        assert all(r.successful for r in probe.set(client, u_star=7.25, mounting="pitch"))
        for topic in ("/gust", "/flap_moment"):     # commands are logged as received
            pub = probe.node.create_publisher(Float64, topic, 10)
            probe.spin_until(lambda: pub.get_subscription_count(), 10, f"the node on {topic}")
            pub.publish(Float64(data=0.001))
        probe.spin_for(1.5)                  # a lco and a diagnostics message after the change
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output
    bags = list((tmp_path / "runs").iterdir())
    assert len(bags) == 1 and bags[0].name.startswith("harvester_sim-")
    bag = bags[0]
    assert sorted(p.name for p in bag.iterdir()) == [f"{bag.name}_0.mcap", "metadata.yaml"]

    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict = {}
    with AnyReader([bag]) as reader:            # through metadata.yaml
        for connection, _, raw in reader.messages():
            kind = connection.msgtype
            again = store.serialize_cdr(store.deserialize_cdr(raw, kind), kind)
            assert bytes(again) == bytes(raw), (connection.topic, kind)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    expected = {f"/{m}/{t}" for m in ("nfom", "nrom")
                for t in ("voltage", "power", "joint_states", "state", "lco", "markers")}
    expected |= {"/clock", "/diagnostics", "/parameter_events", "/inputs", "/gust", "/flap_moment"}
    assert set(counts) == expected, counts

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    log = read_log(bag)
    assert log.complete
    meta = check_bag_metadata(yaml.safe_load(log.metadata["rosbag2"]["serialized_metadata"]))
    assert meta == info
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == counts
    with Reader(bag) as reader:
        assert reader.message_count == sum(counts.values())
    assert main(["info", str(bag), "--json"]) == 0
