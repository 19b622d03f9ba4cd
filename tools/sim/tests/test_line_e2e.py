"""End-to-end: straight-line Cartesian motion on the real ELF in the simulated Uno: jog and
move "line":true follow the straight line (the Jacobian step every frame) and end on it,
a stop ends them, the ik setting takes the Jacobian for point moves and picks, and nothing
ever jumps; the fixed-point firmware does the same in fixed point."""
import math

from huepick import arm as host_arm
from huepick.arm import PulseTrace
from test_firmware_e2e import boot, wait_idle, wait_until_sim_time
from test_motion_safety_e2e import assert_no_jump

# The recorded pulses are whole PCA9685 counts (0.44 deg of a joint): the tip they give
# is this close to where the firmware put it.
COUNT_TOLERANCE_MM = 3.0


def tip_of(status):
    return status["tip"] + [status["pitch"]]


def off_line(point, a, b):
    """Distance (mm) of `point` from the segment a -> b (x, y, z)."""
    d = [b[i] - a[i] for i in range(3)]
    p = [point[i] - a[i] for i in range(3)]
    length2 = sum(v * v for v in d)
    u = max(0.0, min(1.0, sum(p[i] * d[i] for i in range(3)) / length2)) if length2 else 0.0
    return math.dist(point, [a[i] + u * d[i] for i in range(3)])


def tips_between(sim, arm, t_from, t_to):
    history = PulseTrace(sim.trace(), arm.settings)
    tips = []
    for t in range(int(t_from), int(t_to), 20000):
        tips.append(host_arm.tip_position(arm.settings, history.angles_at(t)))
    return tips


def jog_along_a_line(sim, arm, jog_id, end_mm):
    """Jogs the resting tip by (-30, -60, -20) mm: it ends within end_mm of the goal, and
    every frame's tip is on the straight line, within what whole counts let the pulses say."""
    before = tip_of(wait_idle(sim))
    reply, _ = sim.reply_to({"cmd": "jog", "dx": -30, "dy": -60, "dz": -20, "id": jog_id})
    assert reply == {"ok": True, "id": jog_id}
    t_start = sim.time_of(reply)
    arrived = sim.wait_event("arrived", id=jog_id)[-1]
    after = tip_of(wait_idle(sim))
    goal = [before[0] - 30, before[1] - 60, before[2] - 20, before[3]]
    assert all(abs(after[i] - goal[i]) <= end_mm for i in range(4)), (after, goal)
    tips = tips_between(sim, arm, t_start + 20000, sim.time_of(arrived))
    assert len(tips) >= 20
    worst = max(off_line(t, before[:3], goal[:3]) for t in tips)
    assert worst <= COUNT_TOLERANCE_MM, worst


def test_a_jog_moves_the_tip_by_the_asked_millimetres_along_a_straight_line(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    arm = boot(sim)
    assert sim.reply_to({"x": 120, "y": -60, "z": 30, "pitch": 80})[0] == {"ok": True}
    jog_along_a_line(sim, arm, 1, end_mm=0.11)
    assert sim.close() == 0
    assert_no_jump(sim)


def test_a_line_move_ends_on_its_target_and_a_stop_ends_a_jog(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    assert sim.reply_to({"x": 120, "y": -60, "z": 30, "pitch": 80, "line": True, "id": 2})[0] == {"ok": True, "id": 2}
    sim.wait_event("arrived", id=2)
    status = wait_idle(sim)
    assert [round(v, 1) for v in tip_of(status)] == [120.0, -60.0, 30.0, 80.0]
    # Refused from rest only, and before anything moves when the way is blocked.
    assert sim.reply_to({"cmd": "jog"})[0] == {"ok": False, "error": "missing_value", "key": "dx"}
    assert sim.reply_to({"x": 40, "y": 120, "z": 30, "pitch": 80, "line": True})[0] == {
        "ok": False, "error": "unreachable", "why": "path"}
    reply, _ = sim.reply_to({"cmd": "jog", "dx": -30, "dy": -60, "dz": -20, "id": 3})
    assert reply == {"ok": True, "id": 3}
    assert sim.reply_to({"cmd": "jog", "dz": 5})[0] == {"ok": False, "error": "busy"}
    wait_until_sim_time(sim, sim.time_of(reply) + 300000)
    reply, events = sim.reply_to({"cmd": "stop", "id": 4})
    stopped = events + sim.wait_event("stopped", id=3)
    assert reply["ok"] is True and any(e.get("event") == "stopped" and e.get("id") == 3 for e in stopped)
    held = wait_idle(sim)["tip"]
    assert -120 + 1 < held[1] < -60, held  # halted on the way
    assert sim.close() == 0
    assert_no_jump(sim)


def test_the_jacobian_point_solver_moves_and_picks(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    assert sim.reply_to({"cmd": "set", "ik": 1})[0] == {"ok": True}
    assert sim.reply_to({"cmd": "get", "key": "ik"})[0] == {"ok": True, "ik": 1}
    assert sim.reply_to({"x": 150, "y": -40, "z": 30, "pitch": 80, "id": 5})[0] == {"ok": True, "id": 5}
    sim.wait_event("arrived", id=5)
    assert [round(v, 1) for v in tip_of(wait_idle(sim))] == [150.0, -40.0, 30.0, 80.0]
    assert sim.reply_to({"x": 600, "y": 0})[0] == {"ok": False, "error": "unreachable", "why": "too_far"}
    assert sim.reply_to({"cmd": "pick", "x": 150, "y": 60, "id": 6})[0] == {"ok": True, "id": 6}
    sim.wait_event("pick", step="done", id=6, timeout=120)
    assert sim.close() == 0
    assert_no_jump(sim)


def test_the_fixed_point_firmware_follows_lines_and_moves_by_its_jacobian(start_sim, fixed_firmware_elf):
    sim = start_sim(fixed_firmware_elf)
    arm = boot(sim)
    assert sim.reply_to({"x": 120, "y": -60, "z": 30, "pitch": 80, "line": True, "id": 2})[0] == {"ok": True, "id": 2}
    sim.wait_event("arrived", id=2)
    # The table trigonometry puts the tip within 0.05 mm; status gives it to 0.1 mm.
    assert all(abs(a - b) <= 0.15 for a, b in zip(tip_of(wait_idle(sim)), [120, -60, 30, 80]))
    jog_along_a_line(sim, arm, 3, end_mm=0.2)
    # The Jacobian point solver in fixed point: a move and a whole pick.
    assert sim.reply_to({"cmd": "set", "ik": 1})[0] == {"ok": True}
    assert sim.reply_to({"x": 150, "y": -40, "z": 30, "pitch": 80, "id": 5})[0] == {"ok": True, "id": 5}
    sim.wait_event("arrived", id=5)
    assert all(abs(a - b) <= 0.15 for a, b in zip(tip_of(wait_idle(sim)), [150, -40, 30, 80]))
    assert sim.reply_to({"x": 600, "y": 0})[0] == {"ok": False, "error": "unreachable", "why": "too_far"}
    assert sim.reply_to({"cmd": "pick", "x": 150, "y": 60, "id": 6})[0] == {"ok": True, "id": 6}
    sim.wait_event("pick", step="done", id=6, timeout=120)
    assert sim.close() == 0
    assert_no_jump(sim)
