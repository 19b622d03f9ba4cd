"""Independent model of the arm for the end-to-end tests: the firmware's calibration
(from {"cmd":"get"}) turns recorded pulses back into joint angles, and forward kinematics
(README conventions: joints from vertical, positive toward the reach) gives the tip."""
import math

SERVOS = ("base", "shoulder", "elbow", "wrist", "roll", "grip")
JOINTS = SERVOS[:4]
PCA_STEP_US = (121 + 1) / 25.0  # one 12-bit count at 50 Hz (PRESCALE 121): 4.88 us
PCA_FRAME_US = 4096 * PCA_STEP_US  # one PWM frame: 19.988 ms


class Arm:
    def __init__(self, settings):
        self.settings = settings
        self.channel = {s: int(settings[f"{s}_ch"]) for s in SERVOS}
        self.servo_of_channel = {ch: s for s, ch in self.channel.items()}

    def angle(self, servo, pulse_us):
        s = self.settings
        return (pulse_us - s[f"{servo}_zero"]) / s[f"{servo}_us_deg"]

    def pulse(self, servo, angle_deg):
        s = self.settings
        return s[f"{servo}_zero"] + angle_deg * s[f"{servo}_us_deg"]

    def step_deg(self, servo):
        """One PCA9685 count, in degrees of this joint."""
        return PCA_STEP_US / abs(self.settings[f"{servo}_us_deg"])

    def angles_from_pulses(self, pulses):
        """pulses: {servo: us} -> {servo: deg}"""
        return {servo: self.angle(servo, pulses[servo]) for servo in pulses}

    def tip(self, base, shoulder, elbow, wrist):
        """World (x, y, z) of the gripper tip, mm."""
        s = self.settings
        a1 = math.radians(shoulder)
        a2 = a1 + math.radians(elbow)
        a3 = a2 + math.radians(wrist)
        reach = s["L1"] * math.sin(a1) + s["L2"] * math.sin(a2) + s["L3"] * math.sin(a3)
        height = s["L1"] * math.cos(a1) + s["L2"] * math.cos(a2) + s["L3"] * math.cos(a3)
        heading = math.radians(s["arm_yaw"] + base)
        return (s["arm_x"] + reach * math.cos(heading), s["arm_y"] + reach * math.sin(heading),
                s["base_h"] + height)

    def pitch(self, shoulder, elbow, wrist):
        return shoulder + elbow + wrist - 90.0

    def tip_from_pulses(self, pulses):
        a = self.angles_from_pulses(pulses)
        return self.tip(a["base"], a["shoulder"], a["elbow"], a["wrist"])


class PulseHistory:
    """The trace as per-servo step functions of simulated time."""

    def __init__(self, arm, trace):
        self.arm = arm
        self.events = {servo: [] for servo in SERVOS}
        for t_us, channel, pulse in trace:
            servo = arm.servo_of_channel.get(channel)
            if servo:
                self.events[servo].append((t_us, pulse))

    def at(self, servo, t_us):
        """The pulse in force at t_us (None before the first)."""
        value = None
        for t, pulse in self.events[servo]:
            if t > t_us:
                break
            value = pulse
        return value

    def pulses_at(self, t_us, servos=SERVOS):
        return {servo: self.at(servo, t_us) for servo in servos}

    def changes_between(self, servo, t0_us, t1_us):
        return [(t, p) for t, p in self.events[servo] if t0_us < t <= t1_us]

    def last_change(self):
        return max((ev[-1][0] for ev in self.events.values() if ev), default=0)
