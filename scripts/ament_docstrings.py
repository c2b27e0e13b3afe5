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

"""Rewrite multi-line docstrings to the ament pep257 layout (D213, D413)."""

import ast
import re
import sys

SECTION = re.compile(r'^\s*(Parameters|Returns|Raises|Attributes|Yields|Notes|Examples|See Also)'
                     r'\s*\n\s*-+\s*$', re.M)


def docstring_nodes(tree):
    """Yield every string node that is a docstring."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                yield body[0].value


def rewrite(text):
    """Return the source with ament-style multi-line docstrings."""
    tree = ast.parse(text)
    lines = text.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    edits = []
    for node in docstring_nodes(tree):
        start = offsets[node.lineno - 1] + node.col_offset
        end = offsets[node.end_lineno - 1] + node.end_col_offset
        raw = text[start:end]
        prefix = raw[:raw.index('"""')] if '"""' in raw else None
        if prefix is None or '\n' not in raw:
            continue
        body = raw[len(prefix) + 3:-3]
        indent = ' ' * node.col_offset
        if not body.startswith('\n'):
            body = '\n' + indent + body.lstrip()
        if SECTION.search(body):
            stripped = body.rstrip()
            body = stripped + '\n\n' + indent
        edits.append((start, end, prefix + '"""' + body + '"""'))
    for start, end, new in sorted(edits, reverse=True):
        text = text[:start] + new + text[end:]
    return text


def main(paths):
    """Rewrite the files in place."""
    for path in paths:
        with open(path, encoding='utf-8') as stream:
            text = stream.read()
        new = rewrite(text)
        if new != text:
            with open(path, 'w', encoding='utf-8') as stream:
                stream.write(new)


if __name__ == '__main__':
    main(sys.argv[1:])
