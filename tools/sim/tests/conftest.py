import subprocess

import pytest

import simharness


@pytest.fixture(scope="session")
def simulator_binary():
    return simharness.build_simulator()


@pytest.fixture(scope="session")
def probe_elf(simulator_binary):
    return simharness.build_probe()


@pytest.fixture(scope="session")
def firmware_elf(simulator_binary):
    """The real firmware, brought up to date by tools/build-firmware (incremental). Its
    flash/RAM budget is the build step's verdict; these tests run whatever ELF it made."""
    subprocess.run([str(simharness.ROOT / "tools" / "build-firmware")], stdout=subprocess.DEVNULL)
    assert simharness.FIRMWARE_ELF.exists(), "tools/build-firmware made no firmware.elf"
    return simharness.FIRMWARE_ELF


@pytest.fixture(scope="session")
def fixed_firmware_elf(simulator_binary):
    """The fixed-point firmware (tools/build-firmware --ik fixed), brought up to date."""
    subprocess.run([str(simharness.ROOT / "tools" / "build-firmware"), "--ik", "fixed"], stdout=subprocess.DEVNULL)
    elf = simharness.ROOT / "build" / "firmware-fixed" / "firmware.elf"
    assert elf.exists(), "tools/build-firmware --ik fixed made no firmware.elf"
    return elf


@pytest.fixture
def start_sim(tmp_path):
    started = []

    def start(elf, *options, name=None):
        sim = simharness.UnoSim(elf, tmp_path, *options, name=name or f"sim{len(started)}")
        started.append(sim)
        return sim

    yield start
    for sim in started:
        sim.kill()
