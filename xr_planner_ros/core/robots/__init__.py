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
Planar ``X_(n-1) R_p`` robots described by a URDF.

:mod:`.urdf` reads and validates the description, :mod:`.chain` holds the
kinematics and dynamics of the chain and the planning interface
(:class:`~.chain.ChainRobot`), which provides the same methods as
:class:`~xr_planner_ros.core.model.PPRRobot`.
"""

from .chain import ChainRobot, PlanarChain
from .urdf import ChainDescription, JointKind, load_chain_description, UrdfError

__all__ = ['ChainDescription', 'ChainRobot', 'JointKind', 'load_chain_description',
           'PlanarChain', 'UrdfError']
