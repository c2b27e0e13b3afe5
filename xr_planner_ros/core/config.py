# Copyright 2026 xr_planner_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Load the ROS parameter file into typed, validated settings.

``config/ppr.yaml`` is a ROS 2 parameter file: a ``/**`` section shared by
every node and one ``/**/<node>`` section per node (so that it applies in
any namespace). Nested keys are flattened to dotted
names (``robot.m1``), exactly as ROS does.
"""

from dataclasses import dataclass, replace
import math

import yaml

from .constraints import Limits, SamplingSettings, Winding
from .controller import ControllerSettings
from .fast import FastSettings, XiSign
from .flatness import Pose2D
from .model import PPRParameters
from .optimize import (EvolutionarySettings, Method, OptimizerSettings, PlannerMode,
                       PSOSettings, ScanSettings, SQPSettings)
from .params import ALL_PLANNER_PARAMS, spec_table

WILDCARD_SECTION = '/**'
ROBOT_KEYS = ('m1', 'm2', 'm3', 'l3', 'd', 'I3', 'g0')


def flatten(tree, prefix=''):
    """Flatten nested dicts to ``{'a.b': value}``."""
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def read_parameter_file(path, node_name):
    """
    Read a ROS parameter file and merge the ``/**`` and ``node_name`` sections.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML parameter file.
    node_name : str
        Node section to merge over the shared one.

    Returns
    -------
    dict
        Flat ``{dotted_name: value}``.

    """
    try:
        with open(path, encoding='utf-8') as stream:
            document = yaml.safe_load(stream) or {}
    except OSError as exc:
        raise ValueError(f'cannot read parameter file {path}: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise ValueError(f'parameter file {path} is not valid YAML: {exc}') from exc
    if not isinstance(document, dict):
        raise ValueError(f'parameter file {path} must hold a mapping of node sections')
    merged = {}
    for section in (WILDCARD_SECTION, node_name, '/' + node_name,
                    f'{WILDCARD_SECTION}/{node_name}'):
        body = document.get(section) or {}
        merged.update(flatten(body.get('ros__parameters') or {}))
    return merged


def parse_override(text):
    """Split ``NAME=VALUE`` into ``(name, value)``."""
    name, sep, value = text.partition('=')
    if not sep or not name.strip():
        raise ValueError(f'--set expects NAME=VALUE, got {text!r}')
    return name.strip(), value.strip()


def resolve(values, specs, overrides=()):
    """
    Validate values against the specs, with defaults for what is missing.

    Parameters
    ----------
    values : dict
        Flat values read from the file.
    specs : tuple of ParamSpec
        Declared parameters.
    overrides : iterable of (str, object)
        Values that replace file values.

    Returns
    -------
    dict
        Every declared parameter, validated.

    """
    table = spec_table(specs)
    merged = dict(values)
    for name, value in overrides:
        if name not in table:
            raise ValueError(f'unknown parameter {name!r}; see the README for the names')
        merged[name] = value
    return {name: spec.validate(merged.get(name, spec.default)) for name, spec in table.items()}


@dataclass(frozen=True)
class PlannerConfig:
    """
    Everything the planner needs, typed.

    Attributes
    ----------
    robot : PPRParameters
        Robot parameters.
    boundary : dict
        ``xi_s, xi_g, eta_s, eta_g``.
    limits : Limits
        Joint, velocity, acceleration, force and regularity limits.
    winding : Winding
        Allowed winding of the passive joint.
    optimizer : OptimizerSettings
        Method and settings.
    sampling : SamplingSettings
        Check density.
    start, goal : Pose2D
        Default task.
    seed : int
        Seed of the stochastic methods.
    mode : PlannerMode
        ``paper`` or ``fast``.
    fast : FastSettings
        Fast-mode search space, margin and effort.

    """

    robot: PPRParameters
    boundary: dict
    limits: Limits
    winding: Winding
    optimizer: OptimizerSettings
    sampling: SamplingSettings
    start: Pose2D
    goal: Pose2D
    seed: int
    mode: PlannerMode = PlannerMode.PAPER
    fast: FastSettings = FastSettings()


def planner_config(values):
    """Build a :class:`PlannerConfig` from validated flat values."""
    v = values
    robot = robot_parameters(v)
    limits = Limits(position_min=tuple(v['limits.position_min']),
                    position_max=tuple(v['limits.position_max']),
                    velocity=v['limits.velocity'], acceleration=v['limits.acceleration'],
                    force=v['limits.force'], rho_min=v['limits.rho_min'])
    optimizer = OptimizerSettings(
        method=Method(v['optimizer.method']), T_min=v['optimizer.T_min'],
        T_max=v['optimizer.T_max'], boundary_resolution=v['optimizer.boundary_resolution'],
        safety_margin=v['optimizer.safety_margin'],
        pso=PSOSettings(**_section(v, 'optimizer.pso.')),
        scan=ScanSettings(**_section(v, 'optimizer.scan.')),
        sqp=SQPSettings(**_section(v, 'optimizer.sqp.')),
        evolutionary=EvolutionarySettings(**_section(v, 'optimizer.evolutionary.')))
    return PlannerConfig(
        robot=robot, boundary=_section(v, 'boundary.'), limits=limits,
        winding=Winding(v['optimizer.passive_winding']), optimizer=optimizer,
        sampling=SamplingSettings(**_section(v, 'sampling.')),
        start=Pose2D(*v['task.start']), goal=Pose2D(*v['task.goal']),
        seed=v['optimizer.seed'], mode=PlannerMode(v['optimizer.mode']),
        fast=fast_settings(v, optimizer.pso))


def fast_settings(values, pso):
    """:class:`FastSettings` from validated flat values (swarm weights from ``pso``)."""
    v = _section(values, 'optimizer.fast.')
    swarm = replace(pso, particles=v['particles'], iterations=v['iterations'],
                    stall_iterations=v['stall_iterations'], tolerance=v['tolerance'])
    return FastSettings(
        shape_coefficients=v['shape_coefficients'], shape_bound=v['shape_bound'],
        xi_min=v['xi_min'], xi_max=v['xi_max'], xi_sign=XiSign(v['xi_sign']),
        safety_margin=v['safety_margin'], swarm=swarm, polish_rounds=v['polish_rounds'])


def _section(values, prefix):
    """Sub-dict of the values under a dotted prefix, without the prefix."""
    return {k[len(prefix):]: val for k, val in values.items()
            if k.startswith(prefix) and '.' not in k[len(prefix):]}


def load_planner_config(path=None, overrides=(), node_name='planner'):
    """
    Read, override, validate and type the planner's configuration.

    Parameters
    ----------
    path : str, optional
        ROS parameter file; defaults only when omitted.
    overrides : iterable of str
        ``NAME=VALUE`` strings.
    node_name : str
        Node section of the file.

    Returns
    -------
    PlannerConfig
        Typed configuration.

    """
    return planner_config(load_values(path, ALL_PLANNER_PARAMS, node_name, overrides))


def degrees_pose(values):
    """Pose from ``[x, y, theta_deg]``."""
    x, y, theta = (float(v) for v in values)
    return Pose2D(x, y, math.radians(theta))


def robot_parameters(values):
    """:class:`PPRParameters` from validated flat values."""
    return PPRParameters(**{k: values[f'robot.{k}'] for k in ROBOT_KEYS})


def controller_settings(values):
    """:class:`ControllerSettings` from validated flat values."""
    v = values
    return ControllerSettings(
        poles=tuple(v['controller.poles']), hold_kp=v['controller.hold_kp'],
        hold_kd=v['controller.hold_kd'], rho_floor=v['controller.rho_floor'],
        force_limit=v['controller.force_limit'],
        zoh_compensation=v['controller.zoh_compensation'],
        disturbance_gain=v['controller.disturbance_gain'],
        pole_time_product=v['controller.pole_time_product'],
        recovery_ramp_s=v['controller.recovery_ramp_s'],
        rest_velocity_tol=v['controller.rest_velocity_tol'],
        rest_time_s=v['controller.rest_time_s'])


def load_values(path, specs, node_name, overrides=()):
    """Read a parameter file section and validate it against ``specs``."""
    values = read_parameter_file(path, node_name) if path else {}
    return resolve(values, specs, [parse_override(text) for text in overrides])
