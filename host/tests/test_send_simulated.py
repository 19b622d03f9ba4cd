"""`huepick send` against the real firmware in the simulated Uno, whose port resets the board
when it is opened (as the DTR line does on a real Uno)."""
import json
import subprocess

import pytest

from huepick import demo
from huepick.cli import main

FIRMWARE = demo.REPO / "build" / "firmware" / "firmware.elf"


@pytest.fixture
def uno(tmp_path):
    if not FIRMWARE.exists():
        # over the flash budget still leaves an ELF the simulator can run
        subprocess.run([str(demo.REPO / "tools" / "build-firmware")], check=False)
    assert FIRMWARE.exists(), "tools/build-firmware did not produce the firmware ELF"
    simulated = demo.SimulatedUno(tmp_path, realtime=False)
    yield simulated
    simulated.close()


def test_a_set_and_its_save_in_one_send_survive_the_reset_of_the_next_opening(uno, capsys):
    assert main(["send", "--port", uno.port, '{"cmd":"set","arm_x":-40}', '{"cmd":"save"}']) == 0
    replies = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [reply["ok"] for reply in replies] == [True, True]
    assert main(["send", "--port", uno.port, '{"cmd":"get","key":"arm_x"}']) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["arm_x"] == -40
    assert '"settings":"eeprom"' in err  # the board did reset: it read the saved settings back
