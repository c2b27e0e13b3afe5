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
Closed-loop benchmark: tracking against mass mismatch, noise and poles.

Lockstep core simulation (the nodes' lockstep sequence, without DDS) of the
paper task's plan (``--mode paper``, default, or ``fast``) at 200 Hz: final
error, max and RMS tracking error, peak force. Also runs the plain law (no
ZOH compensation, no disturbance observer) for comparison. The poles are
the configured ones; the controller speeds them up for short motions
(``controller.pole_time_product``), so on a fast plan of about 2.5 s every
pole up to -4/s runs at -4/s. ``--json`` prints one JSON object.

    python bench/bench_closed_loop.py [--mode paper|fast] [--winding exact|any]
                                      [--json] [--quick]
"""

import argparse
from dataclasses import asdict, replace
import json
import math

import numpy as np

from xr_planner_ros.core.controller import ControllerSettings
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.simulate import simulate_closed_loop
from xr_planner_ros.resources import default_config_path

MISMATCHES = (0.0, 0.01, 0.02, 0.05)
POLES = (-1.0, -2.0, -4.0)
NOISE = (1e-5, 1e-4)   # position [m, rad], velocity [m/s, rad/s] standard deviations
PLAIN = {'zoh_compensation': False, 'disturbance_gain': 0.0}


def cases(quick):
    """Yield ``(label, mismatch, pole, noise, plain)`` for every case."""
    for mismatch in MISMATCHES:
        for pole in ((-2.0,) if quick else POLES):
            yield 'full', mismatch, pole, None, False
    for mismatch in MISMATCHES:
        yield 'noise', mismatch, -2.0, NOISE, False
    for mismatch in (0.0, 0.05):
        yield 'plain', mismatch, -2.0, None, True


def run_case(plan, mismatch, pole, noise, plain):
    """Simulate one case."""
    settings = ControllerSettings.defaults(poles=(pole,) * 4)
    if plain:
        settings = replace(settings, **PLAIN)
    plant = PPRRobot(plan.robot.params.scaled(1.0 + mismatch))
    position_noise, velocity_noise = noise or (0.0, 0.0)
    return simulate_closed_loop(plan, plant, settings, position_noise=position_noise,
                                velocity_noise=velocity_noise, rng=np.random.default_rng(0))


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--quick', action='store_true', help='poles -2 only')
    parser.add_argument('--mode', choices=('paper', 'fast'), default='paper')
    parser.add_argument('--winding', choices=('exact', 'any'), default='exact')
    args = parser.parse_args()
    config = load_planner_config(str(default_config_path()))
    planner = Planner(config)
    plan = planner.plan(config.start, config.goal, mode=args.mode, winding=args.winding)
    if not args.json:
        print(f'{args.mode} mode, {args.winding} winding: T = {plan.result.T:.6f} s')
    rows = []
    for label, mismatch, pole, noise, plain in cases(args.quick):
        result = run_case(plan, mismatch, pole, noise, plain)
        rows.append({'controller': 'plain DFL' if plain else 'DFL + ZOH + observer',
                     'case': label, 'mismatch': mismatch, 'pole': pole,
                     'noise': list(noise) if noise else None, **asdict(result)})
        if not args.json:
            print_row(rows[-1])
    if args.json:
        print(json.dumps({'T': plan.result.T, 'mode': args.mode, 'winding': args.winding,
                          'rate_hz': 200.0, 'results': rows}, indent=2))


def print_row(r):
    """Print one result line."""
    noise = 'noise' if r['noise'] else '-'
    if r['diverged']:
        print(f"{r['controller']:22} mismatch {100 * r['mismatch']:3.0f}% pole {r['pole']:4.1f} "
              f'{noise:5}  DIVERGED')
        return
    print(f"{r['controller']:22} mismatch {100 * r['mismatch']:3.0f}% pole {r['pole']:4.1f} "
          f"{noise:5}  final {1e3 * r['final_position_error_m']:9.2e} mm "
          f"{math.degrees(r['final_angle_error_rad']):9.2e} deg  "
          f"max {1e3 * r['max_tracking_error_m']:8.2f} mm  rms "
          f"{1e3 * r['rms_tracking_error_m']:7.2f} mm  peak {r['peak_force_n']:6.1f} N")


if __name__ == '__main__':
    main()
