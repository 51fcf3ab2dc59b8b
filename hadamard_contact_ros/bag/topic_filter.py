"""Which topics a recorder or player takes: explicit list, all, include regex, exclude list and regex.

Rules (those of ``ros2 bag record``): a topic is taken if it is listed, or ``all`` is set, or the include
regex matches (``re.search``); then dropped if it is in the exclude list or the exclude regex matches.
Hidden topics (a name component starting with ``_``) are taken only when listed or ``include_hidden``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from hadamard_contact_ros.params.errors import ParameterError


def _compile(pattern: str, what: str) -> re.Pattern[str] | None:
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as e:
        raise ParameterError(f'{what}={pattern!r}: not a valid regular expression ({e})') from None


@dataclass(frozen=True)
class TopicFilter:
    topics: frozenset[str]
    all: bool
    include: re.Pattern[str] | None
    exclude_topics: frozenset[str]
    exclude: re.Pattern[str] | None
    include_hidden: bool

    @classmethod
    def make(cls, topics: Iterable[str] = (), all: bool = False, regex: str = '',
             exclude_topics: Iterable[str] = (), exclude_regex: str = '', include_hidden: bool = False,
             require_choice: bool = True) -> TopicFilter:
        f = cls(frozenset(topics), all, _compile(regex, 'regex'), frozenset(exclude_topics),
                _compile(exclude_regex, 'exclude_regex'), include_hidden)
        if require_choice and not (f.topics or f.all or f.include):
            raise ParameterError('nothing to record: set topics (a list), all_topics:=true or regex')
        return f

    @property
    def selects_everything(self) -> bool:
        return not (self.topics or self.all or self.include)

    def __call__(self, name: str) -> bool:
        listed = name in self.topics
        if not (listed or self.all or (self.include is not None and self.include.search(name))
                or self.selects_everything):
            return False
        if name in self.exclude_topics or (self.exclude is not None and self.exclude.search(name)):
            return False
        if not listed and not self.include_hidden and any(p.startswith('_') for p in name.split('/')):
            return False
        return True
