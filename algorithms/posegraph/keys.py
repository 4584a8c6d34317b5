"""The one key convention of every multi-robot graph in this package.

    robot k (1-based, robotK), pose i   ->  gtsam.symbol(ROBOT_LETTERS[k - 1], i)
    landmark with id j                  ->  gtsam.symbol('l', j)

ROBOT_LETTERS is the alphabet without 'l': robot 1 is 'a', robot 2 'b', ...
robot 11 'k', robot 12 'm', ... robot 25 'z'. So a key says by itself whose
variable it is, graphs of different robots can be merged without renaming,
and `gtsam.DefaultKeyFormatter` prints keys readably (a12, c3, l7). A
single-robot graph (g2o benchmarks) uses robot 1's letter.
"""

from __future__ import annotations

import gtsam

ROBOT_LETTERS = "abcdefghijkmnopqrstuvwxyz"
LANDMARK_LETTER = "l"
MAX_ROBOTS = len(ROBOT_LETTERS)


def pose_key(robot: int, i: int) -> int:
    if not 1 <= robot <= MAX_ROBOTS:
        raise ValueError(f"robot index {robot} outside 1..{MAX_ROBOTS}")
    return gtsam.symbol(ROBOT_LETTERS[robot - 1], int(i))


def landmark_key(landmark_id: int) -> int:
    return gtsam.symbol(LANDMARK_LETTER, int(landmark_id))


def decode(key: int) -> tuple[str, int, int]:
    """("pose", robot, i) or ("landmark", 0, id)."""
    s = gtsam.Symbol(key)
    c = chr(s.chr())
    if c == LANDMARK_LETTER:
        return "landmark", 0, int(s.index())
    if c in ROBOT_LETTERS:
        return "pose", ROBOT_LETTERS.index(c) + 1, int(s.index())
    raise ValueError(f"key {gtsam.DefaultKeyFormatter(key)} follows no convention of this package")


def robot_index(name: str) -> int:
    """robotK -> K."""
    return int(name.removeprefix("robot"))
