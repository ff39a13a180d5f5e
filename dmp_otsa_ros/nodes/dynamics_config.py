"""
dynamics_node's parameters and the world they describe (ROS-free).

:data:`SPECS` is the one table of dynamics_node's parameter names, defaults,
ranges and units (``config/dynamics.yaml`` repeats it; a test keeps the two
equal). :func:`config` turns validated values into the scenario the node flies:
a scenario file (a path, or a name in ``config/scenarios/`` of the source tree or
the installed share directory), or, with ``scenario: none``, the world of the
``vehicle_*``, ``pad_*``, ``push_*``, ``wind_*`` and ``pose_*`` parameters.
"""

from __future__ import annotations

import os

from dmp_otsa_ros.core.frames import BODY_FRAME, WORLD_FRAME
from dmp_otsa_ros.core.params import ParamSpec
from dmp_otsa_ros.sim.scenario import load_scenario, scenario_dir, scenario_from_mapping

__all__ = ['SPECS', 'resolve_scenario', 'scenario_of', 'config']

_V = (-1000.0, 1000.0)
SPECS = (
    ParamSpec('scenario', 'none', 'string', "scenario file path or name in config/scenarios/; "
              "'none': the world of the vehicle_/pad_/push_/wind_/pose_ parameters"),
    ParamSpec('seed', -1, 'int', 'seed of the random draws; -1: the scenario seed', -1, 2 ** 31),
    ParamSpec('rate_hz', 100.0, 'float', 'tick rate: odometry and /clock steps', 10.0, 1000.0,
              unit='Hz'),
    ParamSpec('physics_hz', 500.0, 'float', 'physics integration rate', 50.0, 10000.0, unit='Hz'),
    ParamSpec('publish_clock', False, 'bool', 'own simulated time and publish /clock'),
    ParamSpec('real_time_factor', 1.0, 'float', 'simulated s per wall s with publish_clock',
              0.01, 100.0),
    ParamSpec('lockstep', True, 'bool', 'with publish_clock: wait for the setpoint owed per tick'),
    ParamSpec('lockstep_timeout', 0.1, 'float', 'longest wall wait for that setpoint', 0.001,
              10.0, unit='s'),
    ParamSpec('setpoint_rate_hz', 100.0, 'float', "lockstep: the planner's rate_hz", 1.0,
              1000.0, unit='Hz'),
    ParamSpec('on_done', 'land', 'choice', "after planner/state DONE: 'land' descends as "
              "ArduPilot's LAND mode (the bridge's on_done), 'none' keeps the planner's hold",
              choices=('land', 'none')),
    ParamSpec('setpoint_timeout', 3.0, 'float', 'no setpoint this long: hold the last position',
              0.01, 60.0, unit='s'),
    ParamSpec('frame_id', WORLD_FRAME, 'string', 'world frame (ENU) of odometry and poses'),
    ParamSpec('child_frame_id', BODY_FRAME, 'string', 'body frame (FLU) of vehicle/odometry'),
    ParamSpec('vehicle_start', (0.0, 0.0, 2.0), 'vector3', 'hover start', *_V, unit='m'),
    ParamSpec('vehicle_yaw', 0.0, 'float', 'start heading', -6.3, 6.3, unit='rad'),
    ParamSpec('pad_start', (-1.0, 1.0, 0.0), 'vector3', 'pad top centre at t = 0', *_V, unit='m'),
    ParamSpec('pad_velocity', (0.0, 0.0, 0.0), 'vector3', 'constant pad velocity', -10.0, 10.0,
              unit='m/s'),
    ParamSpec('pad_yaw', 0.0, 'float', "heading of the pad's long side", -6.3, 6.3, unit='rad'),
    ParamSpec('push_force', (0.0, 0.0, 0.0), 'vector3', 'impulse force (0: none)', -1e3, 1e3,
              unit='N'),
    ParamSpec('push_duration', 2.0, 'float', 'impulse duration', 0.0, 1e3, unit='s'),
    ParamSpec('push_start_phase', 0.2, 'float', 'the impulse starts at this phase s', 0.0, 1.0),
    ParamSpec('wind_speed', 0.0, 'float', 'mean wind speed v_mag (eq. 28; 0: none)', 0.0, 100.0,
              unit='m/s'),
    ParamSpec('wind_direction_deg', 0.0, 'float', 'mean direction the wind blows towards',
              -360.0, 360.0, unit='deg'),
    ParamSpec('pose_rate_hz', 100.0, 'float', 'goal/pose rate', 1.0, 1000.0, unit='Hz'),
    ParamSpec('pose_noise_std', 0.0, 'float', 'goal/pose position noise', 0.0, 10.0, unit='m'),
    ParamSpec('pose_dropout_probability', 0.0, 'float', 'chance a goal/pose is lost', 0.0, 1.0),
)


def resolve_scenario(name: str) -> str:
    """Return ``name`` if it is a file, else the path ``<config/scenarios>/<name>.yaml``."""
    if os.path.isfile(name):
        return name
    path = os.path.join(scenario_dir(), name if name.endswith('.yaml') else name + '.yaml')
    if not os.path.isfile(path):
        raise ValueError(f'parameter \'scenario\' = {name!r} is invalid: no such file, and no '
                         f'{os.path.basename(path)} in {scenario_dir()}')
    return path


def scenario_of(v: dict):
    """Return the :class:`~dmp_otsa_ros.sim.scenario.Scenario` of the parameter values ``v``."""
    if v['scenario'].lower() != 'none':
        return load_scenario(resolve_scenario(v['scenario']))
    dist = []
    if any(v['push_force']):
        dist.append({'type': 'impulse', 'force': list(v['push_force']),
                     'duration': v['push_duration'], 'start_phase': v['push_start_phase']})
    if v['wind_speed'] > 0.0:
        dist.append({'type': 'wind', 'speed': v['wind_speed'],
                     'direction_deg': v['wind_direction_deg']})
    return scenario_from_mapping({
        'name': 'parameters', 'description': 'dynamics_node parameters',
        'vehicle': {'start': list(v['vehicle_start']), 'yaw': v['vehicle_yaw']},
        'pad': {'start': list(v['pad_start']), 'velocity': list(v['pad_velocity']),
                'yaw': v['pad_yaw']}, 'disturbances': dist,
        'measurement': {'rate_hz': v['pose_rate_hz'], 'position_std': v['pose_noise_std'],
                        'dropout_probability': v['pose_dropout_probability']}},
        'dynamics_node parameters')


def config(v: dict):
    """(values, scenario); ValueError (ScenarioError) names what is wrong."""
    return v, scenario_of(v)
