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
Tests of the comparison figures of ``xr-plan --plot DIR [--optimum FILE]``.

``main(argv)`` runs in-process with a small fast-mode swarm. What a figure
shows is read back from its PNG ``Description`` text (the legend labels);
the optimum is a hand-written straight-line solution in the format of
``bench/collocation.py --save``.
"""

import json
import math

import numpy as np
import pytest
from test_cli import run_cli

from xr_planner_ros import plan_figures as plots

FAST_ARGS = ('--mode', 'fast', '--set', 'optimizer.fast.iterations=20',
             '--set', 'optimizer.fast.particles=12', '--set', 'optimizer.fast.polish_rounds=20')
PAPER_T = '16.3846'
COMPARISON_FIGURES = ('compare_forces.png', 'compare_theta.png', 'compare_link_path.png')
PLAN_FIGURE_COUNT = 8
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
EXIT_FEASIBLE, EXIT_BAD_INPUT = 0, 2
ERROR_PREFIX = 'xr-plan: error: '
FAKE_T = 0.9
FAKE_NODES = 11
FAKE_FORCE = 40.0
START, GOAL = (0.5, 1.0, 0.0), (1.5, 2.0, math.pi / 4.0)


def fake_solution(winding='exact', T=FAKE_T):
    """Return a straight-line solution from start to goal, as ``--save`` writes it."""
    s = np.linspace(0.0, 1.0, FAKE_NODES)
    q = np.array(START) + np.outer(s, np.subtract(GOAL, START))
    f = FAKE_FORCE * np.column_stack([np.cos(math.pi * s), -np.cos(math.pi * s)])
    return {'winding': winding, 'T': T, 'turns': 0, 't': (T * s).tolist(), 'q': q.tolist(),
            'f': f.tolist()}


def write_json(path, doc):
    """Write a document (or raw text) and return the path as a string."""
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding='utf-8')
    return str(path)


def description(path):
    """Return the PNG ``Description`` text of a figure (its legend labels)."""
    image = pytest.importorskip('PIL.Image')
    with image.open(path) as png:
        return png.text.get('Description', '')


def assert_comparison_figures(out):
    """Check the plan figures and the non-empty comparison PNGs; return their texts."""
    names = {p.name for p in out.iterdir()}
    assert set(COMPARISON_FIGURES) <= names
    assert len(names) == PLAN_FIGURE_COUNT + len(COMPARISON_FIGURES)
    texts = []
    for name in COMPARISON_FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > len(PNG_SIGNATURE), name
        texts.append(description(out / name))
    return texts


def test_plot_writes_the_comparison_with_the_other_mode(capsys, tmp_path):
    """Plot a fast plan: the comparison figures show it beside the paper plan, no optimum."""
    out = tmp_path / 'figures'
    code, _, err = run_cli(capsys, *FAST_ARGS, '--plot', str(out))
    assert code == EXIT_FEASIBLE, err
    for text in assert_comparison_figures(out):
        assert 'fast mode, T = ' in text and 'paper mode, T = ' in text
        assert 'optimum' not in text


def test_optimum_is_added_to_the_comparison(capsys, tmp_path):
    """Plot with ``--optimum``: every comparison figure also shows the optimum and its T."""
    out = tmp_path / 'figures'
    optimum = write_json(tmp_path / 'optimum.json', fake_solution())
    code, _, err = run_cli(capsys, *FAST_ARGS, '--plot', str(out), '--optimum', optimum)
    assert code == EXIT_FEASIBLE, err
    for text in assert_comparison_figures(out):
        assert 'fast mode' in text and 'paper mode' in text
        assert f'optimum (collocation), T = {FAKE_T:.3f} s' in text


def test_optimum_file_keyed_by_winding(tmp_path):
    """Read a ``--winding both`` file: one optimum per winding, picked by the plan's."""
    doc = {'exact': fake_solution('exact'), 'any': fake_solution('any', T=2 * FAKE_T)}
    optima = plots.load_optima(write_json(tmp_path / 'both.json', doc))
    assert sorted(optima) == ['any', 'exact']
    assert plots.pick_optimum(optima, 'any').T == 2 * FAKE_T
    assert plots.pick_optimum(optima, 'exact').q.shape == (FAKE_NODES, 3)


def bad_documents():
    """Malformed optimum files: (id, file content)."""
    short_q = fake_solution()
    short_q['q'] = short_q['q'][:-1]
    flat_f = fake_solution()
    flat_f['f'] = [row[0] for row in flat_f['f']]
    late_end = fake_solution()
    late_end['T'] = 2 * FAKE_T
    return [
        ('truncated JSON', json.dumps(fake_solution())[:-10]),
        ('not an object', '[1, 2, 3]'),
        ('missing q', json.dumps({k: v for k, v in fake_solution().items() if k != 'q'})),
        ('unknown winding', json.dumps(fake_solution(winding='sideways'))),
        ('rows differ', json.dumps(short_q)),
        ('f is 1-D', json.dumps(flat_f)),
        ('t does not reach T', json.dumps(late_end)),
        ('NaN T', json.dumps(fake_solution(T=float('nan')))),
    ]


@pytest.mark.parametrize('content', [doc for _, doc in bad_documents()],
                         ids=[name for name, _ in bad_documents()])
def test_malformed_optimum_exits_2_with_one_error_line(capsys, tmp_path, content):
    """Reject a malformed ``--optimum`` file before planning: exit 2, one error line."""
    optimum = write_json(tmp_path / 'optimum.json', content)
    code, out, err = run_cli(capsys, *FAST_ARGS, '--plot', str(tmp_path / 'figures'),
                             '--optimum', optimum)
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR_PREFIX), err
    assert 'optimum file' in lines[0] and not out
    assert not (tmp_path / 'figures').exists()


@pytest.mark.parametrize('argv', [
    ('--plot', '{dir}/figures', '--optimum', '{dir}/missing.json'),
    ('--optimum', '{dir}/optimum.json'),
    ('--T', PAPER_T, '--plot', '{dir}/figures', '--optimum', '{dir}/any.json'),
], ids=['missing file', 'without --plot', 'no solution of the plan winding'])
def test_unusable_optimum_exits_2_with_one_error_line(capsys, tmp_path, argv):
    """Reject a missing file, ``--optimum`` alone, or a file of the other winding: exit 2."""
    write_json(tmp_path / 'optimum.json', fake_solution())
    write_json(tmp_path / 'any.json', fake_solution('any'))
    code, out, err = run_cli(capsys, *(a.format(dir=tmp_path) for a in argv))
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR_PREFIX), err
    assert not out


def test_plot_without_an_other_mode_plan_warns_and_succeeds(capsys, tmp_path):
    """With gravity, paper mode's fixed xi cannot plan: a warning, the plan's own figures."""
    out = tmp_path / 'figures'
    code, _, err = run_cli(capsys, *FAST_ARGS, '--set', 'robot.g0=1.0', '--plot', str(out))
    assert code == EXIT_FEASIBLE, err
    assert 'warning: no paper-mode plan' in err
    assert len(list(out.iterdir())) == PLAN_FIGURE_COUNT
