"""Middleware settings that every node process of the package starts with.

Fast DDS (Jazzy's default rmw) reads its XML profiles from ``FASTRTPS_DEFAULT_PROFILES_FILE`` when the
process's first participant is created (at ``rclpy.init``). :func:`use_profiles` names the package's
``fastdds_profiles.xml`` there (the file says what it changes and why) unless the variable is set already:
a profiles file of the user's own wins. Other rmw implementations ignore the variable.
:func:`participant_threads` tells whether a Fast DDS participant is still alive in the process.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from hadamard_contact_ros.ros.realtime import threads

PROFILES_VAR = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILES = Path(__file__).with_name('fastdds_profiles.xml')


def use_profiles(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Call before ``rclpy.init``; returns the profiles file in effect (None: Fast DDS defaults)."""
    if PROFILES_VAR not in environ and PROFILES.is_file():
        environ[PROFILES_VAR] = str(PROFILES)
    return environ.get(PROFILES_VAR)


PARTICIPANT_THREAD = 'dds.ev.'
"""Name prefix of the event thread every Fast DDS participant runs until it is destroyed (Fast DDS 2.14)."""


def participant_threads(task_dir: Path = Path('/proc/self/task')) -> list[str]:
    """The names of this process's threads that belong to a live Fast DDS participant (Linux; [] elsewhere).

    After ``rclpy.shutdown`` with every node destroyed there is none: the participant goes with the last
    node. One left means something still holds an rcl node, and the participant would be destroyed by
    C++'s static destructors at the exit, where no teardown deadline or crash dump works any more."""
    return sorted(name for _, name in threads(task_dir) if name.startswith(PARTICIPANT_THREAD))
