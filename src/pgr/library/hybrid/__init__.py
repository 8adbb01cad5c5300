"""The hybrid core: the rules that end or explain a run (:mod:`.rules`), the events and outcomes
(:mod:`.events`), the gain switching at singular stops (:mod:`.switching`), and the
:class:`Regulator` that puts them together around PGR-O for one robot (:mod:`.regulator`)."""

from pgr.library.hybrid.events import Event, EventKind, EventLog, Outcome, Status
from pgr.library.hybrid.regulator import Command, Regulator
from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import STRATEGIES, SwitchDecision, SwitchingConfig, restart_at_stop, switch_gains

__all__ = [
    "Regulator",
    "Command",
    "Termination",
    "SwitchingConfig",
    "SwitchDecision",
    "STRATEGIES",
    "switch_gains",
    "restart_at_stop",
    "Event",
    "EventKind",
    "EventLog",
    "Outcome",
    "Status",
]
