"""How a GUI or scene action that fails reaches the user: as a notification in their own tab.

Every viser callback of the planner runs through ``guarded``: an action the server refuses
(``RefusedError``, with a title and the reason) or any other error becomes a notification for
the tab whose action it was, and the server goes on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

Notify = Callable[[str, str, str], None]  # title, body, colour
Notifier = Callable[[viser.ClientHandle | None], Notify]  # the tab's notify (None: every tab)


class RefusedError(Exception):
    """An action or value the server does not accept; nothing was changed."""

    def __init__(self, title: str, problem: str) -> None:
        self.title, self.problem = title, problem
        super().__init__(problem)


def guarded(notifier: Notifier, action: Callable[[Notify, Any], None]) -> Callable[[Any], None]:
    """A viser callback running ``action(notify, event)``; errors go to the event's tab.

    An event without a client (the server set the value itself, or the tab has gone) reports
    to every tab.
    """

    def run(event: Any) -> None:
        notify = notifier(getattr(event, "client", None))
        try:
            action(notify, event)
        except RefusedError as exc:
            notify(exc.title, exc.problem, "red")
        except Exception as exc:  # a GUI action never stops the server
            notify("That did not work", f"{type(exc).__name__}: {exc}", "red")

    return run
