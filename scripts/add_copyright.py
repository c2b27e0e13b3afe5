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

"""Prepend the package's copyright and license header to Python files missing it."""

import sys

HEADER = '''# Copyright 2026 xr_planner_ros contributors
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

'''
MARKER = '# Copyright 2026 xr_planner_ros contributors'


def add_header(path):
    """Insert the header (after a shebang line, if any); return whether it changed."""
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    if MARKER in text[:400]:
        return False
    shebang = ''
    if text.startswith('#!'):
        shebang, _, text = text.partition('\n')
        shebang += '\n'
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(shebang + HEADER + text)
    return True


if __name__ == '__main__':
    for name in sys.argv[1:]:
        add_header(name)
