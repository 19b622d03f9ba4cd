"""The arm for the end-to-end tests: the firmware's calibration (from {"cmd":"get"}) turns
recorded pulses back into joint angles, and huepick.arm's forward kinematics (README
conventions) gives the tip; huepick.arm.PulseTrace replays the recorded pulses. Only what
the tests add lives here: pulse steps and the PWM frame."""
from huepick import arm as host_arm
from huepick.arm import SERVOS

JOINTS = host_arm.ARM_JOINTS
PCA_STEP_US = (121 + 1) / 25.0  # one 12-bit count at 50 Hz (PRESCALE 121): 4.88 us
PCA_FRAME_US = 4096 * PCA_STEP_US  # one PWM frame: 19.988 ms


class Arm:
    def __init__(self, settings):
        self.settings = settings
        self.channel = {s: int(settings[f"{s}_ch"]) for s in SERVOS}
        self.servo_of_channel = {ch: s for s, ch in self.channel.items()}

    def angle(self, servo, pulse_us):
        return host_arm.pulse_to_angle(pulse_us, self.settings, servo)

    def pulse(self, servo, angle_deg):
        s = self.settings
        return s[f"{servo}_zero"] + angle_deg * s[f"{servo}_us_deg"]

    def step_deg(self, servo):
        """One PCA9685 count, in degrees of this joint."""
        return PCA_STEP_US / abs(self.settings[f"{servo}_us_deg"])
