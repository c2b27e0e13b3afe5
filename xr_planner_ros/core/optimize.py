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
Former home of the paper-mode search, kept so that older imports still work.

The search now lives in rooms of its own: :mod:`.result` (modes, methods,
statuses, :class:`PlanResult`), :mod:`.search_settings` (the settings),
:mod:`.boundary` (multi-section onto feasibility boundaries) and
:mod:`.paper_mode` (the four methods). Import from those.
"""

from .boundary import refine_boundaries  # noqa: F401
from .paper_mode import evaluate_fixed, minimum_time, SEARCH_PRECISIONS  # noqa: F401
from .result import cancelled_result, Method, PlannerMode, PlanResult, Status  # noqa: F401
from .search_settings import (EvolutionarySettings, MAX_SCAN_POINTS,  # noqa: F401
                              OptimizerSettings, PSOSettings, ScanSettings, SQPSettings)
