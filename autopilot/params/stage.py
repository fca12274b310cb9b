"""The parameter stage: the table the ground station and a parameter file change, and the
configuration in force, changed only at a step boundary. A pure core (a file is read and
written only when the autopilot was given one).

``ParameterStage(configs, param_file, event)`` builds the table from the configuration;
``load_file(t_s)`` loads the file (MAVProxy's ``param save`` format) into it;
``apply(now_s)`` turns the pending changes into new frozen configuration
(``apply.apply_changes``: a refused change is an event and the value in force stays) and
says whether it changed, for the step to hand each stage its part (``configure``);
``applied(now_s, res)`` logs them and saves the file.
When each change takes effect: docs/parameters.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from .apply import ApplyResult, apply_changes, build_param_table
from .files import load_params, save_params


class ParameterStage:
    def __init__(self, configs, param_file: Path | None, event: Callable[..., None]) -> None:
        self.configs = configs
        self.table = build_param_table(configs)
        self.file = param_file
        self.event = event   # (t_s, text): the step's event log

    def load_file(self, t_s: float) -> None:
        if self.file is None:
            return
        report = load_params(self.file, self.table)
        if report.file_found:
            self.event(t_s, f"parameters from {self.file}: {report.summary()}")

    def apply(self, now_s: float) -> tuple[ApplyResult, bool] | None:
        """The pending changes applied: ``(result, whether the configuration changed)``, None
        when nothing was pending (refusals are events; then call ``applied``)."""
        changes = self.table.pending_changes()
        if not changes:
            return None
        res = apply_changes(self.configs, changes)
        for r in res.refused:
            self.event(now_s, f"parameter {r.name} = {r.value} refused ({r.reason}); {r.value_in_force} stays")
        changed = res.configs is not self.configs
        self.configs = res.configs
        return res, changed

    def applied(self, now_s: float, res: ApplyResult) -> None:
        """Events for the applied changes; the file saved (atomically) when there is one."""
        for name in res.applied:
            self.event(now_s, f"parameter {name} = {self.table.get(name):g}")
        if self.file is not None and res.applied:
            save_params(self.file, self.table)
