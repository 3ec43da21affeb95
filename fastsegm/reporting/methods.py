"""The methods file (METHODS.yaml): which methods the report shows, in what order, how labelled and coloured.

Written by the workflow from its config (or by hand for `fastsegm report` outside it)::

    methods:                      # table order = this order
      - {name: ours, label: Ours, color: "#1f77b4", kind: protocol, protocol: ours, head: falkon,
         benchmark_n_B: {synth_ycbv: 10, synth_ho3d: 10}}
      - {name: ours_ridge, label: "Ours (ridge)", kind: protocol, protocol: ours, head: ridge}
      - {name: full, label: "Mask R-CNN (full)", color: "#d62728", kind: baseline, baseline: full}
    variants: {no_shuffle: [ours, full], random_init: [ours]}
    trials: 3

A method's *role* is the paper method it stands for, which the paper's numbers and claims are keyed
by: a protocol with the paper's head (`PAPER_HEAD`) plays its protocol's role (`ours`,
`ours_serial`, `oos`, ...), a baseline its baseline's (`full`, `output_layers`, ...). A method with
another head (e.g. `ours_ridge`) has no role: it appears in every table, but never in a claim.
A method found in the results but not in the file is shown after the listed ones, labelled by its
name, and plays the role of its own name (results written before the methods file existed).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

from fastsegm.reporting.published import load_yaml_resource

#: The head of the paper's kernel methods: only methods with this head play a paper role.
PAPER_HEAD = "falkon"
#: The paper's own method (a role): bold in the tables, the subject of the stream setting.
MAIN_ROLE = "ours"
KINDS = ("protocol", "baseline")
_METHOD_KEYS = ("name", "label", "color", "kind", "protocol", "baseline", "head", "benchmark_n_B", "trials")
_TOP_KEYS = ("methods", "variants", "trials", "variant_trials")
#: How a variant changes a row's label, per kind of method ({label} is the method's label). The
#: wording says what the workflow does for the variant, which differs between kinds.
VARIANT_WORDING = {
    "baseline": {"one_epoch": "1 epoch: {label}", "no_shuffle": "1 epoch, no shuffling: {label}"},
    "protocol": {"no_shuffle": "{label} (no Stage-2 shuffle)",
                 "random_init": "{label} (randomly initialised network)",
                 "incremental": "{label} (taught object by object)",
                 "stream": "{label} (trained from a stream)",
                 "depth_masks": "{label} (masks from depth)"},
}


@dataclasses.dataclass(frozen=True)
class Method:
    """One entry of the methods file. role: the paper method it stands for, None if none."""

    name: str
    label: str
    color: str | None
    kind: str
    target: str                      # the protocol or baseline it runs
    head: str | None
    benchmark_n_B: dict[str, int]
    trials: int | None = None         # this method's own trial count, when not the file's

    @property
    def role(self) -> str | None:
        if self.kind == "baseline":
            return self.target
        return self.target if (self.head or PAPER_HEAD) == PAPER_HEAD else None


@dataclasses.dataclass
class MethodTable:
    """The methods file, checked: methods in table order, variants per method, trials, roles."""

    methods: list[Method]
    variants: dict[str, list[str]]
    trials: int | None
    where: str
    roles: dict[str, str]            # role -> the method playing it
    # Fewer trials for some configurations: "random_init", "no_shuffle", "budgets" (budget points).
    variant_trials: dict[str, int] = dataclasses.field(default_factory=dict)

    def get(self, method: str) -> Method | None:
        return next((m for m in self.methods if m.name == method), None)

    @property
    def baselines(self) -> set[str]:
        return {m.name for m in self.methods if m.kind == "baseline"}

    def role_of(self, method: str) -> str | None:
        """The role a method's name plays: its entry's role, its own name when it is not listed."""
        entry = self.get(method)
        return method if entry is None else entry.role

    def method_for(self, role: str) -> str:
        """The method playing `role` (the role's own name when no listed method plays it)."""
        return self.roles.get(role, role)

    def cell_for_role(self, role_cell: str) -> str:
        """"ours@no_shuffle" (a paper row) -> the cell of the method playing `ours`, same variant."""
        role, sep, variant = role_cell.partition("@")
        return self.method_for(role) + sep + variant

    def role_cell(self, cell: str) -> str | None:
        """The inverse: a measured cell -> the paper's cell of its role (None when it has none)."""
        method, sep, variant = cell.partition("@")
        role = self.role_of(method)
        return None if role is None else role + sep + variant

    def sort_key(self, cell: str) -> tuple:
        """Table order: the file's method order, then the method's listed variants, then the rest."""
        method, _, variant = cell.partition("@")
        names = [m.name for m in self.methods]
        rank = names.index(method) if method in names else len(names)
        listed = [v for v, members in self.variants.items() if method in members]
        vrank = -1 if not variant else listed.index(variant) if variant in listed else len(listed)
        return (rank, method if rank == len(names) else "", vrank, variant)

    def label(self, cell: str) -> str:
        """Display label of a cell, e.g. "full@no_shuffle" -> "1 epoch, no shuffling: Mask R-CNN (full)"."""
        method, _, variant = cell.partition("@")
        entry = self.get(method)
        label = entry.label if entry is not None else method
        if not variant:
            return label
        kind = entry.kind if entry is not None else "protocol"
        wording = VARIANT_WORDING[kind].get(variant, "{label} (" + variant + ")")
        return wording.format(label=label)

    def color(self, cell: str) -> str | None:
        """The method's colour (None: the plotting library's next colour)."""
        entry = self.get(cell.partition("@")[0])
        return entry.color if entry is not None else None

    def configured_cells(self, method: str) -> list[str]:
        """The cells the workflow runs for a listed method: itself and each variant it is listed under."""
        return [method] + [f"{method}@{v}" for v, members in self.variants.items() if method in members]


def _method(entry: Any, where: str) -> Method:
    if not isinstance(entry, Mapping):
        raise ValueError(f"{where}: expected a mapping with name and kind, got {entry!r}")
    unknown = sorted(set(entry) - set(_METHOD_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; a method has {list(_METHOD_KEYS)}")
    name, kind = entry.get("name"), entry.get("kind")
    if not isinstance(name, str) or not name or "@" in name:
        raise ValueError(f"{where}: name = {name!r}: expected a non-empty string without '@'")
    if kind not in KINDS:
        raise ValueError(f"{where} ({name}): kind = {kind!r}: expected one of {list(KINDS)}")
    target = entry.get(kind)
    if not isinstance(target, str) or not target:
        raise ValueError(f"{where} ({name}): a {kind} method names its {kind} (e.g. {kind}: {name})")
    for key in ("label", "color", "head"):
        if entry.get(key) is not None and not isinstance(entry[key], str):
            raise ValueError(f"{where} ({name}): {key} = {entry[key]!r}: expected a string")
    n_B = entry.get("benchmark_n_B") or {}
    if not isinstance(n_B, Mapping) or not all(
            isinstance(k, str) and isinstance(v, int) and not isinstance(v, bool) and v >= 1 for k, v in n_B.items()):
        raise ValueError(f"{where} ({name}): benchmark_n_B = {n_B!r}: expected {{dataset: n_B >= 1}}")
    trials = entry.get("trials")
    if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int) or trials < 1):
        raise ValueError(f"{where} ({name}): trials = {trials!r}: expected an integer >= 1")
    return Method(name, entry.get("label") or name, entry.get("color"), kind, target, entry.get("head"), dict(n_B),
                  trials)


def load_methods(path: str | Path) -> MethodTable:
    """The methods file at `path`, checked.

    Raises FileNotFoundError for a missing file; ValueError naming the file and entry for a bad or
    unknown key, a duplicate name, a variant listing an unknown method, bad trials, or two methods
    playing one role where neither has the role's name (the claims could not tell which to use).
    """
    data, where = load_yaml_resource(path, "")
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; a methods file has {list(_TOP_KEYS)}")
    entries = data.get("methods")
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{where}: 'methods' must be a non-empty list (table order)")
    methods = [_method(e, f"{where}: methods[{i}]") for i, e in enumerate(entries)]
    names = [m.name for m in methods]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{where}: method name(s) {twice} listed twice")
    variants = data.get("variants") or {}
    if not isinstance(variants, Mapping):
        raise ValueError(f"{where}: 'variants' must map a variant to a list of methods")
    for variant, members in variants.items():
        if not isinstance(members, list) or any(m not in names for m in members):
            raise ValueError(f"{where}: variants.{variant} = {members!r}: expected a list of the methods {names}")
    trials = data.get("trials")
    if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int) or trials < 1):
        raise ValueError(f"{where}: trials = {trials!r}: expected an integer >= 1")
    variant_trials = data.get("variant_trials") or {}
    if not isinstance(variant_trials, Mapping) or any(
            isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in variant_trials.values()):
        raise ValueError(f"{where}: variant_trials = {variant_trials!r}: expected a mapping of variant -> "
                         f"an integer >= 1")
    roles: dict[str, str] = {}
    for method in methods:
        role = method.role
        if role is None:
            continue
        held = roles.get(role)
        if held is not None and role not in (held, method.name):
            raise ValueError(f"{where}: methods {held!r} and {method.name!r} both play the paper's {role!r} "
                             f"({method.kind} {role}, head {PAPER_HEAD}); name one of them {role!r}")
        if held is None or method.name == role:
            roles[role] = method.name
    return MethodTable(methods, {str(k): list(v) for k, v in variants.items()}, trials, where, roles,
                       {str(k): int(v) for k, v in variant_trials.items()})
