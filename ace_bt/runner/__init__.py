"""The episode runner: the step loop, navigation, events, metrics, outputs, record/replay.

What it is: the public names of the runner's modules — :func:`run_episode`,
:class:`EpisodeConfig`, :class:`Episode`, :class:`EpisodeResult` (:mod:`.episode`),
:class:`Events` and :func:`read_events` (:mod:`.events`), :func:`replay` and
:func:`load_recording` (:mod:`.record`). What it is not: the simulator, the plugins or the
experiment format.
"""

from __future__ import annotations

from ace_bt.runner.episode import Episode, EpisodeConfig, EpisodeResult, run_episode
from ace_bt.runner.events import Events, read_events
from ace_bt.runner.record import load_recording, replay, replay_pipeline
from ace_bt.runner.summary import SUMMARY_FIELDS

__all__ = [
    "SUMMARY_FIELDS",
    "Episode",
    "EpisodeConfig",
    "EpisodeResult",
    "Events",
    "load_recording",
    "read_events",
    "replay",
    "replay_pipeline",
    "run_episode",
]
