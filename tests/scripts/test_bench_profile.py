"""scripts/bench_profile.py: a py-spy stack is put where its leaf-most known frame says, and the
process tree is read from /proc."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))

import bench_profile as bp  # noqa: E402


def test_a_stack_goes_to_its_leaf_most_known_frame():
    render = "<module> (sim_node:10);loop (sim_bridge.py:500);step (simulation.py:200);render (renderer.py:80)"
    assert bp._category(render) == "rendering", "the leaf decides, not the simulation loop above it"
    assert bp._category("loop (sim_bridge.py:500);step (simulation.py:200);stepSimulation (x:1)") == "physics"
    assert bp._category("cb (controller_ros.py:400);update (ur5e_controller/tracking/tracker.py:50)") == "tracking"
    assert bp._category("cb (object_detect_node:30);run (onnxruntime/session.py:200)") == "detector"
    assert bp._category("_on_image (controller_ros.py:300);imgmsg_to_cv2 (cv_bridge/core.py:160)") == \
        "image transport and conversion"
    assert bp._category("main (foo.py:1);bar (baz.py:2)") == "other Python"


def test_a_thread_that_waits_is_idle_and_one_that_works_is_not():
    assert bp._idle("run (threading.py:1);_run (rospy/impl/tcpros_pubsub.py:400);wait (threading.py:320);"
                    "Condition.wait (threading.py:320)")
    assert bp._idle("receive_loop (rospy/impl/tcpros_base.py:800);recv_buff (rospy/impl/tcpros_base.py:106)")
    assert not bp._idle("receive_loop (rospy/impl/tcpros_base.py:800);recv_buff (rospy/impl/tcpros_base.py:108)")
    assert not bp._idle("step (simulation.py:200);stepSimulation (x:1)")
    assert not bp._idle("Condition.wait (threading.py:320);render (renderer.py:80)"), "the leaf decides"


def test_the_process_tree_holds_the_children():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        tree = bp._tree(os.getpid())
        assert os.getpid() in tree and child.pid in tree
        assert bp._cpu_s(child.pid) is not None and bp._python(child.pid)
    finally:
        child.kill()
        child.wait()
