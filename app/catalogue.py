"""The scenarios the Scenario dropdown offers: the shipped files and the ones given in this run.

A browser can send any value for the dropdown; only a name offered here is loaded, and no path
is ever built from what it sent. Uploaded scenarios (and one given on the command line) are held
in memory, at most ``MAX_UPLOADED`` uploads, the oldest dropped first.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from agv_core.sim.scenario import Scenario, load
from app.refusal import RefusedError

SCENARIOS = Path(__file__).resolve().parent.parent / "assets" / "scenarios"  # the shipped files
DEFAULT_SCENARIO = SCENARIOS / "paper_s1.toml"  # what agv serve starts on without a file
MAX_UPLOADED = 8
SHOWN_CHARS = 60  # of a refused value, in the refusal


class Catalogue:
    """Dropdown labels -> scenarios."""

    def __init__(self, folder: Path = SCENARIOS) -> None:
        self._shipped = {p.stem: p for p in sorted(folder.glob("*.toml"))}
        self._given: dict[str, Scenario] = {}
        self._uploaded: OrderedDict[str, Scenario] = OrderedDict()

    def labels(self) -> tuple[str, ...]:
        return (*self._shipped, *self._given, *self._uploaded)

    def get(self, label: str) -> Scenario:
        """The scenario offered as ``label``; RefusedError for anything not offered."""
        if label in self._shipped:
            return load(self._shipped[label])
        scenario = self._given.get(label) or self._uploaded.get(label)
        if scenario is None:
            shown = label if len(label) <= SHOWN_CHARS else label[:SHOWN_CHARS] + "..."
            raise RefusedError("Scenario refused", f"{shown!r} is not one of the offered scenarios")
        return scenario

    def label_of(self, scenario: Scenario) -> str | None:
        """The label of a shipped scenario equal to ``scenario``, else None."""
        path = self._shipped.get(scenario.name)
        return scenario.name if path is not None and load(path) == scenario else None

    def add_given(self, scenario: Scenario) -> str:
        """Offer the scenario the server was started on (not a shipped one)."""
        label = self._free_label(scenario.name, "given")
        self._given[label] = scenario
        return label

    def add_upload(self, scenario: Scenario) -> str:
        """Offer an uploaded scenario; one with the same label replaces it."""
        label = self._free_label(scenario.name, "uploaded", reuse=self._uploaded)
        self._uploaded.pop(label, None)
        self._uploaded[label] = scenario
        while len(self._uploaded) > MAX_UPLOADED:
            self._uploaded.popitem(last=False)
        return label

    def _free_label(self, name: str, kind: str, reuse: dict | None = None) -> str:
        taken = set(self.labels()) - set(reuse or ())
        return name if name not in taken else f"{name} ({kind})"
