"""Middleware settings that every node process of the package starts with.

Fast DDS (Jazzy's default rmw) reads its XML profiles from ``FASTRTPS_DEFAULT_PROFILES_FILE`` when the
process's first participant is created (at ``rclpy.init``). :func:`use_profiles` names the package's
``fastdds_profiles.xml`` there (the file says what it changes and why) unless the variable is set already:
a profiles file of the user's own wins. Other rmw implementations ignore the variable.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILES_VAR = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILES = Path(__file__).with_name('fastdds_profiles.xml')


def use_profiles(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Call before ``rclpy.init``; returns the profiles file in effect (None: Fast DDS defaults)."""
    if PROFILES_VAR not in environ and PROFILES.is_file():
        environ[PROFILES_VAR] = str(PROFILES)
    return environ.get(PROFILES_VAR)
