"""A training protocol as data: the ordered steps of docs/method.md#protocols, built from three
kinds of parts.

- `Extract(modules, proposals, phase)`: one feature pass over the training list sampling the
  given modules' features (`fastsegm.features.extract_features`); `proposals` says which RPN gives
  F_d's proposals ("pretrained", or "online" once an On-line RPN is installed).
- `Fit(modules)`: fit those on-line modules on the features of the passes that sampled them
  (`fastsegm.heads.fit_online_modules`).
- `InstallOnlineRPN()`: put the fitted On-line RPN in place of the model's RPN, so that the next
  pass takes its proposals from it (Ours Serial).

Ours, Ours Serial and O-OS (fastsegm.protocols.registry) are these parts in a different order;
`Protocol.check` rejects an order that cannot run (a fit before its features, an on-line pass
before an On-line RPN exists, ...). Steps before the first `Fit` depend only on the pre-trained
network: they run once per trial at the largest n_B and serve the whole n_B sweep. Steps after
it depend on modules fitted at one n_B, so they run once per n_B.
"""

from __future__ import annotations

import dataclasses
from typing import Union

MODULES = ("rpn", "detection", "segmentation")
PROPOSAL_SOURCES = ("pretrained", "online")
#: Timing phase names of the feature passes (fastsegm.timing conventions).
PASS_PHASES = ("extraction", "extraction_serial")


def _modules(modules: tuple[str, ...] | list[str], where: str) -> tuple[str, ...]:
    modules = tuple(modules)
    unknown = [m for m in modules if m not in MODULES]
    if unknown or not modules or len(set(modules)) != len(modules):
        raise ValueError(f"{where}: modules must be distinct names among {MODULES}, got {list(modules)}")
    return tuple(m for m in MODULES if m in modules)


@dataclasses.dataclass(frozen=True)
class Extract:
    """A feature pass sampling `modules`, F_d's proposals from `proposals`, timed as `phase`."""

    modules: tuple[str, ...]
    proposals: str = "pretrained"
    phase: str = "extraction"

    def __post_init__(self) -> None:
        object.__setattr__(self, "modules", _modules(self.modules, "Extract"))
        if self.proposals not in PROPOSAL_SOURCES:
            raise ValueError(f"Extract: proposals must be one of {PROPOSAL_SOURCES}, got {self.proposals!r}")
        if self.phase not in PASS_PHASES:
            raise ValueError(f"Extract: phase must be one of {PASS_PHASES}, got {self.phase!r}")

    @property
    def label(self) -> str:
        """A name for this pass's cache folder, e.g. `extraction_rpn-detection-segmentation`."""
        return f"{self.phase}_{'-'.join(self.modules)}"


@dataclasses.dataclass(frozen=True)
class Fit:
    """Fit the on-line `modules` on the features the earlier passes sampled for them."""

    modules: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "modules", _modules(self.modules, "Fit"))


@dataclasses.dataclass(frozen=True)
class InstallOnlineRPN:
    """Replace the network's RPN by the fitted On-line RPN for the passes that follow."""


Step = Union[Extract, Fit, InstallOnlineRPN]


@dataclasses.dataclass(frozen=True)
class Protocol:
    """A named training protocol.

    name: the registry name, also `RunMeta.method` (e.g. "ours"). steps: the ordered steps.
    test_proposals: which RPN proposes boxes at test time, "online" (the fitted On-line RPN)
    or "pretrained" (the network's own RPN, O-OS). description: one line for `--help` and reports.
    """

    name: str
    steps: tuple[Step, ...]
    test_proposals: str
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        self.check()

    def check(self) -> None:
        """Raise ValueError (naming the protocol and the step) unless the steps can run in order."""
        where = f"protocol {self.name!r}"
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"protocol name must be a non-empty string, got {self.name!r}")
        extracted: set[str] = set()
        fitted: set[str] = set()
        installed = False
        for index, step in enumerate(self.steps):
            at = f"{where}, step {index} ({type(step).__name__})"
            if isinstance(step, Extract):
                if step.proposals == "online" and not installed:
                    raise ValueError(f"{at}: takes On-line RPN proposals, but no On-line RPN is installed before it")
                if "detection" not in step.modules and step.proposals != "pretrained":
                    raise ValueError(f"{at}: a pass without detection samples uses no proposals")
                again = sorted(set(step.modules) & extracted)
                if again:
                    raise ValueError(f"{at}: modules {again} are sampled twice")
                extracted |= set(step.modules)
            elif isinstance(step, Fit):
                missing = sorted(set(step.modules) - extracted)
                if missing:
                    raise ValueError(f"{at}: fits {missing} before any pass sampled their features")
                again = sorted(set(step.modules) & fitted)
                if again:
                    raise ValueError(f"{at}: modules {again} are fitted twice")
                fitted |= set(step.modules)
            elif isinstance(step, InstallOnlineRPN):
                if "rpn" not in fitted:
                    raise ValueError(f"{at}: no On-line RPN has been fitted before it")
                installed = True
            else:
                raise ValueError(f"{at}: unknown step type; expected Extract, Fit or InstallOnlineRPN")
        if "detection" not in fitted:
            raise ValueError(f"{where}: never fits the detection module (nothing to predict with)")
        unfitted = sorted(extracted - fitted)
        if unfitted:
            raise ValueError(f"{where}: samples {unfitted} but never fits them")
        if self.test_proposals not in PROPOSAL_SOURCES:
            raise ValueError(f"{where}: test_proposals must be one of {PROPOSAL_SOURCES}, "
                             f"got {self.test_proposals!r}")
        if self.test_proposals == "online" and "rpn" not in fitted:
            raise ValueError(f"{where}: proposes with the On-line RPN at test time but never fits it")

    @property
    def shared_steps(self) -> tuple[Step, ...]:
        """The steps before the first Fit: run once per trial, at the largest n_B of the sweep."""
        for index, step in enumerate(self.steps):
            if isinstance(step, Fit):
                return self.steps[:index]
        return self.steps

    @property
    def per_n_B_steps(self) -> tuple[Step, ...]:
        """The steps from the first Fit on: run once per n_B (they use modules fitted at that n_B)."""
        return self.steps[len(self.shared_steps):]

    @property
    def fitted_modules(self) -> tuple[str, ...]:
        """Every module the protocol fits, in the order rpn, detection, segmentation."""
        names = {m for step in self.steps if isinstance(step, Fit) for m in step.modules}
        return tuple(m for m in MODULES if m in names)

    def describe_steps(self) -> list[str]:
        """The steps as short strings, e.g. ["extract rpn+detection+segmentation (pretrained RPN)", ...]."""
        lines = []
        for step in self.steps:
            if isinstance(step, Extract):
                source = f" ({step.proposals} RPN proposals)" if "detection" in step.modules else ""
                lines.append(f"{step.phase}: {'+'.join(step.modules)}{source}")
            elif isinstance(step, Fit):
                lines.append(f"fit {'+'.join(step.modules)}")
            else:
                lines.append("install the On-line RPN")
        return lines
