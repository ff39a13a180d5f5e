"""The SITL harness without an autopilot: finding it, instances, frames of the push/wind."""

from __future__ import annotations

import math
import os
import socket
import stat

import numpy as np
import pytest

from dmp_otsa_ros.nodes.dynamics_config import resolve_scenario
from dmp_otsa_ros.sim.scenario import load_scenario
from dmp_otsa_ros.sitl import SitlNotFound, SitlProcess, find_binary, find_defaults
from dmp_otsa_ros.sitl.gcs import enu_accel_to_body_frd, wind_from_bearing_deg
from dmp_otsa_ros.sitl.graph import check_scenario
from dmp_otsa_ros.sitl.process import PORT_STEP, free_instance


def _fake_binary(directory, name='arducopter', parm=True):
    path = directory / name
    path.write_text('#!/bin/sh\nexit 0\n')
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    if parm:
        (directory / 'copter.parm').write_text('FRAME_CLASS 1\n')
    return str(path)


def test_binary_from_env_then_path(tmp_path):
    named = _fake_binary(tmp_path)
    assert find_binary({'ARDUPILOT_SITL': named, 'PATH': ''}) == named
    assert find_binary({'ARDUPILOT_SITL': str(tmp_path / 'missing'), 'PATH': ''}) is None
    on_path = tmp_path / 'bin'
    on_path.mkdir()
    found = _fake_binary(on_path)
    assert find_binary({'PATH': str(on_path)}) == found
    assert find_binary({'PATH': str(tmp_path / 'empty')}) is None


def test_defaults_from_env_else_beside_the_binary(tmp_path):
    binary = _fake_binary(tmp_path)
    assert find_defaults(binary, {}) == str(tmp_path / 'copter.parm')
    other = tmp_path / 'other.parm'
    other.write_text('')
    assert find_defaults(binary, {'ARDUPILOT_DEFAULTS': str(other)}) == str(other)
    os.remove(tmp_path / 'copter.parm')
    assert find_defaults(binary, {}) is None


def test_no_binary_says_how_to_get_one(monkeypatch, tmp_path):
    monkeypatch.setenv('ARDUPILOT_SITL', str(tmp_path / 'nothing'))
    with pytest.raises(SitlNotFound, match='ARDUPILOT_SITL.*waf'):
        SitlProcess()


def test_free_instance_skips_a_busy_one():
    first = free_instance()
    with socket.socket() as s:
        s.bind(('0.0.0.0', 5760 + PORT_STEP * first))
        assert free_instance(first) > first


def test_command_line_and_ports(tmp_path):
    binary = _fake_binary(tmp_path)
    p = SitlProcess(binary=binary, instance=3)
    assert p.url == 'tcp:127.0.0.1:5790' and p.gcs_url == 'tcp:127.0.0.1:5792'
    cmd = p.command()
    assert cmd[0] == binary and cmd[cmd.index('-I') + 1] == '3' and '--wipe' in cmd
    assert cmd[cmd.index('--defaults') + 1] == str(tmp_path / 'copter.parm')


def test_a_binary_that_exits_at_once_is_reported(tmp_path):
    p = SitlProcess(binary=_fake_binary(tmp_path))
    with pytest.raises(RuntimeError, match='exited with status 0'):
        p.start(timeout=5.0)
    p.stop()
    assert p.workdir is None


@pytest.mark.parametrize('yaw, enu, frd', [
    (math.pi / 2, (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),     # facing north, pushed north: forward
    (0.0, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),             # facing east, pushed east: forward
    (0.0, (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)),            # facing east, pushed north: left
    (math.pi / 2, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),     # facing north, pushed east: right
    (0.3, (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)),            # up is -z in FRD
])
def test_push_in_the_body_frame(yaw, enu, frd):
    np.testing.assert_allclose(enu_accel_to_body_frd(enu, yaw), frd, atol=1e-12)


def test_push_keeps_its_size_at_any_yaw():
    rng = np.random.default_rng(4)
    for _ in range(20):
        a, yaw = rng.normal(size=3), rng.uniform(-math.pi, math.pi)
        assert np.linalg.norm(enu_accel_to_body_frd(a, yaw)) == pytest.approx(np.linalg.norm(a))


@pytest.mark.parametrize('towards_deg, from_bearing', [(0.0, 270.0), (90.0, 180.0),
                                                       (180.0, 90.0), (-90.0, 0.0)])
def test_wind_direction_is_the_bearing_it_comes_from(towards_deg, from_bearing):
    assert wind_from_bearing_deg(math.radians(towards_deg)) == pytest.approx(from_bearing)


def test_sitl_flies_stationary_ground_pads_only():
    check_scenario(load_scenario(resolve_scenario('ivb_impulse')))
    check_scenario(load_scenario(resolve_scenario('vd_wind')))
    for name in ('ivc_moving_goal', 've_moving', 'vd_pull'):
        with pytest.raises(ValueError, match='moves|trigger|rope'):
            check_scenario(load_scenario(resolve_scenario(name)))


def test_landing_sim_sitl_refuses_before_starting_an_autopilot(monkeypatch, tmp_path, capsys):
    from dmp_otsa_ros.cli import landing_sim
    monkeypatch.setenv('ARDUPILOT_SITL', str(tmp_path / 'no-such-binary'))
    assert landing_sim.main(['--autopilot', 'sitl', '--quiet']) == 1
    assert 'no ArduPilot SITL found' in capsys.readouterr().err
    assert landing_sim.main(['--autopilot', 'sitl', '--scenario', 'ivc_moving_goal']) == 1
    assert 'its pad moves' in capsys.readouterr().err
