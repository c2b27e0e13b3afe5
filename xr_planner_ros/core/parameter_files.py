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

from dataclasses import dataclass
import difflib
import math
import os
import re
from typing import ClassVar

import yaml

from .constraints import Limits, SamplingSettings, Winding
from .controller import ControllerSettings
from .flatness import Pose2D
from .free_mode import FastSettings
from .model import PPRParameters
from .parameter_table import (ALL_PLANNER_PARAMS, EVERY_NODE_PARAMS, is_ros_parameter, NODE_PARAMS,
                              spec_table, TableSection)
from .result import PlannerMode
from .robots.configured import chain_limits, configured_chain
from .search_settings import OptimizerSettings

ROS_PARAMETERS = 'ros__parameters'
# difflib ratio from which a declared name is offered as the one meant.
CLOSE_NAME_CUTOFF = 0.6
# Characters of an unexpected document quoted in an error.
SHOWN_CHARS = 40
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


@dataclass(frozen=True)
class NodeSection:
    """
    One node section of a ROS parameter file.

    Attributes
    ----------
    pattern : str
        Node name pattern (``/**``, ``/**/planner``, ``/arm1/planner``...),
        nested YAML keys joined by ``/``, with a leading ``/``.
    values : dict
        Flat ``{dotted_name: value}`` of its ``ros__parameters``.

    """

    pattern: str
    values: dict

    @property
    def shared(self):
        """Whether the section applies to nodes of any name (its last token is a wildcard)."""
        return self.pattern.rsplit('/', 1)[-1] in ('*', '**')

    def applies_to(self, fqn):
        """Whether the section applies to the node of fully qualified name ``fqn``."""
        return re.fullmatch(_pattern_regex(self.pattern), fqn) is not None


def _pattern_regex(pattern):
    """Regex of a node name pattern: ``*`` one name token, ``**`` zero or more tokens."""
    parts = []
    for token in pattern.strip('/').split('/'):
        parts.append({'**': '(/[^/]+)*', '*': '/[^/]+'}.get(token, '/' + re.escape(token)))
    return ''.join(parts)


def node_fqn(node_name, namespace='/'):
    """Fully qualified name of a node: ``/ns/name`` (``/name`` at the root)."""
    return f'{namespace.rstrip("/")}/{node_name}' if namespace else f'/{node_name}'


def parameter_sections(path):
    """
    Read a ROS parameter file into its node sections, in file order.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML parameter file.

    Returns
    -------
    list of NodeSection
        Every section holding ``ros__parameters``.

    Raises
    ------
    ValueError
        With a one-line reason: the file is missing, a directory, not YAML,
        empty, not a mapping, or has a section without ``ros__parameters``
        or a list mixing types (which ROS cannot read).

    """
    if os.path.isdir(path):
        raise ValueError(f'parameter file {path} is a directory, not a file')
    try:
        with open(path, encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
    except OSError as exc:
        raise ValueError(f'cannot read parameter file {path}: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise ValueError(f'parameter file {path} is not valid YAML: {_yaml_reason(exc)}') \
            from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f'parameter file {path} is not UTF-8 text: {exc.reason}') from exc
    if document is None:
        raise ValueError(f'parameter file {path} is empty')
    if not isinstance(document, dict):
        raise ValueError(f'parameter file {path} must hold a mapping of node sections '
                         f'(/**: ros__parameters: ...), got {type(document).__name__} '
                         f'{str(document)[:SHOWN_CHARS]!r}')
    sections = list(_sections(document, '', path))
    if not sections:
        raise ValueError(f'parameter file {path} has no {ROS_PARAMETERS} section')
    return sections


def _sections(tree, prefix, path):
    """Yield the node sections of a mapping whose keys are node name tokens."""
    for key, body in tree.items():
        if key == ROS_PARAMETERS:
            if body is not None and not isinstance(body, dict):
                raise ValueError(f'parameter file {path}: {prefix or "/"}: {ROS_PARAMETERS} '
                                 f'must be a mapping of names to values')
            values = flatten(body or {})
            _check_lists(values, path)
            yield NodeSection(pattern='/' + prefix.strip('/'), values=values)
        elif isinstance(body, dict):
            yield from _sections(body, f'{prefix}/{str(key).strip("/")}', path)
        else:
            raise ValueError(f'parameter file {path}: {prefix}/{key} is not inside a node '
                             f'section\'s {ROS_PARAMETERS}')


def _check_lists(values, path):
    """Reject lists ROS cannot read: items of mixed types."""
    for name, value in values.items():
        if isinstance(value, list) and len({type(item) for item in value}) > 1:
            raise ValueError(f'parameter file {path}: {name}: the items of a list must all '
                             f'have one type (write 1.0, not 1, in a list of doubles)')


def _yaml_reason(exc):
    """One line from a PyYAML error: the problem and where."""
    problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
    mark = getattr(exc, 'problem_mark', None)
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    return f'{problem}{where}'


def check_parameter_names(path, node_name, specs, namespace='/'):
    """
    Refuse a parameter file with a name the node does not declare.

    Sections that apply to the node (by its name and namespace) are checked:
    one for nodes of any name (``/**``) against every node of the package,
    one for this node by name against ``specs``. ROS's own parameters
    (``use_sim_time``...) pass everywhere.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML parameter file.
    node_name : str
        The node's name.
    specs : tuple of ParamSpec
        The node's declared parameters.
    namespace : str
        The node's namespace.

    Raises
    ------
    ValueError
        One line naming the file, the section and the unknown name, with the
        closest declared name when there is one.

    """
    own = set(spec_table(specs))
    every = set(spec_table(EVERY_NODE_PARAMS))
    fqn = node_fqn(node_name, namespace)
    for section in parameter_sections(path):
        if not section.applies_to(fqn):
            continue
        known = every if section.shared else own
        for name in section.values:
            if name not in known and not is_ros_parameter(name):
                raise ValueError(f'parameter file {path}: unknown parameter {name!r} in '
                                 f'section {section.pattern!r}{did_you_mean(name, known)}')


# ROS options that take a value (``--ros-args -r A:=B``...); the others are flags.
ROS_VALUE_OPTIONS = ('-r', '--remap', '-p', '--param', '--params-file', '-e', '--enclave',
                     '--log-level', '--log-config-file', '--log-file-name')
ROS_ARGS, ROS_ARGS_END = '--ros-args', '--'


@dataclass(frozen=True)
class RosArguments:
    """
    What a node's ROS command-line arguments say about its parameters.

    Attributes
    ----------
    params_files : tuple of str
        ``--params-file`` values, in order.
    parameters : tuple of (str, str)
        ``(node, name)`` of each ``-p [node:]name:=value`` (node ``''``
        when not given).
    remaps : dict
        ``{'__node': ..., '__ns': ...}`` of the remappings for this node.

    """

    params_files: tuple
    parameters: tuple
    remaps: dict


def ros_arguments(argv, node_name):
    """
    Pick the parameter files, ``-p`` names and name remappings from ``argv``.

    Only the ``--ros-args ... [--]`` parts count, as for ``rclpy.init``;
    remappings targeted at another node (``other:__ns:=/x``) are left out.
    """
    files, parameters, remaps = [], [], {}
    option, inside = None, False
    for token in argv:
        if option is not None:
            if option == '--params-file':
                files.append(token)
            elif option in ('-p', '--param'):
                target, _, name = token.partition(':=')[0].rpartition(':')
                parameters.append((target, name))
            elif option in ('-r', '--remap'):
                _remap(token, node_name, remaps)
            option = None
        elif token == ROS_ARGS:
            inside = True
        elif inside and token == ROS_ARGS_END:
            inside = False
        elif inside and token in ROS_VALUE_OPTIONS:
            option = token
    return RosArguments(params_files=tuple(files), parameters=tuple(parameters),
                        remaps=remaps)


def _remap(token, node_name, remaps):
    """Keep a ``[node:]__node:=`` or ``__ns:=`` remapping that applies to ``node_name``."""
    lhs, sep, rhs = token.partition(':=')
    target, _, key = lhs.rpartition(':')
    if sep and target in ('', node_name):
        key = '__node' if key == '__name' else key
        if key in ('__node', '__ns'):
            remaps[key] = rhs


def check_ros_arguments(argv, node_name, specs):
    """
    Refuse ROS arguments whose parameter files or ``-p`` names the node cannot use.

    Parameters
    ----------
    argv : list of str
        The node's command line (the ``--ros-args`` parts are read).
    node_name : str
        The node's name before any ``__node`` remapping.
    specs : tuple of ParamSpec or None
        The node's declared parameters; None for a node without an entry in
        ``NODE_PARAMS``, whose files are checked for their form only.

    Raises
    ------
    ValueError
        One line: a parameter file that cannot be read (missing, a
        directory, not YAML, empty, no node sections) or that names an
        undeclared parameter, or ``-p`` with an undeclared name.

    """
    ros = ros_arguments(argv, node_name)
    name = ros.remaps.get('__node', node_name)
    namespace = '/' + ros.remaps.get('__ns', '/').strip('/')
    if specs is None:
        for path in ros.params_files:
            parameter_sections(path)
        return
    for path in ros.params_files:
        check_parameter_names(path, name, specs, namespace)
    own = set(spec_table(specs))
    for target, parameter in ros.parameters:
        if target in ('', name) and parameter not in own and not is_ros_parameter(parameter):
            raise ValueError(f'unknown parameter {parameter!r} in -p {parameter}:=...'
                             f'{did_you_mean(parameter, own)}')


def check_package_parameter_file(path, namespace='/'):
    """
    Check a parameter file for every node of the package; return its foreign sections.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML parameter file.
    namespace : str
        Namespace the nodes run in.

    Returns
    -------
    list of str
        Patterns of the sections that apply to none of the package's nodes
        (``/**/planer``: a typo, or a section for another node).

    Raises
    ------
    ValueError
        As :func:`check_parameter_names` for the first node that refuses it.

    """
    for node_name, specs in NODE_PARAMS.items():
        check_parameter_names(path, node_name, specs, namespace)
    nodes = [node_fqn(name, namespace) for name in NODE_PARAMS]
    return [section.pattern for section in parameter_sections(path)
            if not any(section.applies_to(fqn) for fqn in nodes)]


def did_you_mean(name, known):
    """Return ``'; did you mean 'x'?'`` for the closest known name, or ``''``."""
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=CLOSE_NAME_CUTOFF)
    return f'; did you mean {close[0]!r}?' if close else ''


def read_parameter_file(path, node_name, namespace='/'):
    """
    Read a ROS parameter file and merge the sections that apply to a node.

    Sections for nodes of any name (``/**``) come first, then those naming
    the node (``planner``, ``/planner``, ``/**/planner``...), so a node's own
    section wins.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML parameter file.
    node_name : str
        Name of the node (a pattern such as ``/**/planner`` stands for its
        last token).
    namespace : str
        Namespace of the node.

    Returns
    -------
    dict
        Flat ``{dotted_name: value}``.

    """
    fqn = node_fqn(node_name.rsplit('/', 1)[-1], namespace)
    sections = [s for s in parameter_sections(path) if s.applies_to(fqn)]
    merged = {}
    for section in sorted(sections, key=lambda s: not s.shared):
        merged.update(section.values)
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
class TaskBoundary(TableSection):
    """
    Compensator values at the ends of a rest-to-rest task (``boundary.*``).

    Attributes
    ----------
    xi_s, xi_g : float
        CP acceleration along the link at start and goal [m/s^2].
    eta_s, eta_g : float
        Its rate at start and goal [m/s^3].

    """

    SECTION: ClassVar[str] = 'boundary.'

    xi_s: float
    xi_g: float
    eta_s: float
    eta_g: float


@dataclass(frozen=True)
class PlannerConfig:
    """
    Everything the planner needs, typed.

    Attributes
    ----------
    robot : PPRParameters
        Robot parameters.
    boundary : TaskBoundary
        Compensator values at start and goal.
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
    chain : ChainRobot or None
        The URDF chain of ``robot_description`` or ``robot.urdf_file``;
        None for the PPR robot of ``robot``.

    """

    robot: PPRParameters
    boundary: TaskBoundary
    limits: Limits
    winding: Winding
    optimizer: OptimizerSettings
    sampling: SamplingSettings
    start: Pose2D
    goal: Pose2D
    seed: int
    mode: PlannerMode
    fast: FastSettings
    chain: object


def planner_config(values, search_dirs=None):
    """
    Build a :class:`PlannerConfig` from validated flat values.

    ``search_dirs`` are where a relative ``robot.urdf_file`` is looked up
    after the working directory (default: the package share).
    """
    v = values
    robot = robot_parameters(v)
    chain = configured_chain(v, _share_dirs() if search_dirs is None else search_dirs)
    if chain is not None:
        limits = chain_limits(chain, v)
    else:
        limits = Limits(position_min=tuple(v['limits.position_min']),
                        position_max=tuple(v['limits.position_max']),
                        velocity=v['limits.velocity'], acceleration=v['limits.acceleration'],
                        force=v['limits.force'], rho_min=v['limits.rho_min'],
                        singularity_min=v['limits.singularity_min'])
    return PlannerConfig(
        robot=robot, boundary=TaskBoundary.from_values(v), limits=limits,
        winding=Winding(v['optimizer.passive_winding']),
        optimizer=OptimizerSettings.from_values(v), sampling=SamplingSettings.from_values(v),
        start=Pose2D(*v['task.start']), goal=Pose2D(*v['task.goal']),
        seed=v['optimizer.seed'], mode=PlannerMode(v['optimizer.mode']),
        fast=FastSettings.from_values(v), chain=chain)


def _share_dirs():
    """Return the package share directory, where relative URDF paths are looked up."""
    from ..resources import share_directory
    return (share_directory(),)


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
    return ControllerSettings.from_values(values)


def load_values(path, specs, node_name, overrides=()):
    """
    Read a parameter file section and validate it against ``specs``.

    A name the node does not declare (its table in ``NODE_PARAMS``, else
    ``specs``) is refused, as the node itself refuses it at start-up.
    """
    values = {}
    if path:
        check_parameter_names(path, node_name, NODE_PARAMS.get(node_name, specs))
        values = read_parameter_file(path, node_name)
    return resolve(values, specs, [parse_override(text) for text in overrides])
