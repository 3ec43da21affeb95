"""Which parameters each Mask R-CNN baseline trains, and which output layers it re-initialises.

docs/method.md#baselines (Sec. IV-A, App. C):
- `full`: everything trains except the stem, the first backbone stage and the normalisation layers
  (BatchNorm, GroupNorm, FrozenBatchNorm); the RPN output layers are warm-started from the
  FEATURE-TASK; the box predictor and the mask logits are new (the TARGET classes).
- `output_layers`: the RPN objectness / box-delta convs, the box predictor and the mask logits are
  re-initialised; nothing else trains.
- `store_features`: the same parameters as `output_layers` (it only changes where the backbone
  maps come from, see `fastsegm.baselines.stored_maps`).

The output layers are found through the preset's `FeatureTaps` (`rpn_objectness`, `rpn_deltas`,
`box_predictor`, `mask_logits`), and the stem and first stage from the backbone's own children
(see `stem_and_first_stage`), so every preset works without names written here.
"""

from __future__ import annotations

import dataclasses
from typing import Iterable

import torch
from torch import nn
from torchvision.ops.misc import FrozenBatchNorm2d

from fastsegm.models.taps import FeatureTaps, get_submodule

BASELINES = ("full", "output_layers", "store_features")
#: Baselines whose backbone, RPN conv and RoI heads stay frozen.
FROZEN_BODY_BASELINES = ("output_layers", "store_features")
#: Normalisation layers: their affine parameters never train (their statistics, if any, are frozen).
NORM_TYPES = (nn.modules.batchnorm._NormBase, nn.GroupNorm, nn.LayerNorm, FrozenBatchNorm2d)


def check_baseline(baseline: str) -> str:
    """Return `baseline` if it is one of BASELINES, else raise ValueError naming the known ones."""
    if baseline not in BASELINES:
        raise ValueError(f"unknown baseline {baseline!r}; expected one of {list(BASELINES)}")
    return baseline


def backbone_body(model: nn.Module) -> tuple[str, nn.Module]:
    """(dotted path, module) of the backbone's stage sequence: `backbone.body` for torchvision's
    FPN backbones (the ResNet inside the FPN wrapper), else `backbone` itself."""
    backbone = model.backbone
    if isinstance(getattr(backbone, "body", None), nn.Module):
        return "backbone.body", backbone.body
    return "backbone", backbone


def stem_and_first_stage(model: nn.Module) -> list[str]:
    """Dotted paths of the stem and the first stage of the backbone.

    The stem is either the loose layers before the first container child (ResNet's conv1, bn1,
    relu, maxpool) or, when the body starts with a container (tiny_c4's `stem`), that container.
    The first stage is the next child holding parameters (ResNet's layer1, tiny_c4's stage2).
    Raises ValueError when the body has fewer than two children with parameters.
    """
    prefix, body = backbone_body(model)
    children = list(body.named_children())
    leading = []
    for name, child in children:
        if list(child.children()):
            break
        leading.append(name)
    stem = leading if leading else [children[0][0]] if children else []
    rest = [(n, c) for n, c in children if n not in stem]
    stage = next((n for n, c in rest if any(True for _ in c.parameters())), None)
    if not any(any(True for _ in getattr(body, n).parameters()) for n in stem) or stage is None:
        raise ValueError(f"{prefix} has no recognisable stem and first stage (children: "
                         f"{[n for n, _ in children]}); the full baseline cannot tell what to freeze")
    return [f"{prefix}.{name}" for name in stem + [stage]]


def norm_parameter_names(model: nn.Module) -> set[str]:
    """Names (as in `model.named_parameters()`) of the parameters of every normalisation layer."""
    names = set()
    for module_name, module in model.named_modules():
        if isinstance(module, NORM_TYPES):
            names.update(f"{module_name}.{p}" if module_name else p
                         for p, _ in module.named_parameters(recurse=False))
    return names


def output_layer_paths(taps: FeatureTaps, baseline: str) -> list[str]:
    """Dotted paths of the layers `baseline` re-initialises: the box predictor and the mask logits
    for every baseline (the TARGET classes are new); also the RPN output convs for the baselines
    that do not warm-start them."""
    paths = [taps.box_predictor, taps.mask_logits]
    if check_baseline(baseline) in FROZEN_BODY_BASELINES:
        paths = [taps.rpn_objectness, taps.rpn_deltas] + paths
    return paths


def _init_rpn_output(layer: nn.Module) -> None:
    # torchvision's RPNHead initialisation of its output convs.
    nn.init.normal_(layer.weight, std=0.01)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)


def _init_mask_logits(layer: nn.Module) -> None:
    # torchvision's MaskRCNNPredictor initialisation.
    nn.init.kaiming_normal_(layer.weight, mode="fan_out", nonlinearity="relu")
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)


def _init_default(layer: nn.Module) -> None:
    layer.reset_parameters()  # torchvision's FastRCNNPredictor keeps nn.Linear's own init


def _weight_layers(module: nn.Module) -> list[nn.Module]:
    layers = [m for m in module.modules() if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear))]
    if not layers:
        raise ValueError(f"output layer {type(module).__name__} holds no Conv/Linear layer to re-initialise")
    return layers


def reinitialise(model: nn.Module, taps: FeatureTaps, paths: Iterable[str], seed: int) -> None:
    """Re-initialise the layers at `paths` as torchvision initialises them, from `seed` only
    (the caller's random state is left alone), so two runs with one seed start alike."""
    initialisers = {taps.rpn_objectness: _init_rpn_output, taps.rpn_deltas: _init_rpn_output,
                    taps.mask_logits: _init_mask_logits}
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        for path in paths:
            init = initialisers.get(path, _init_default)
            with torch.no_grad():
                for layer in _weight_layers(get_submodule(model, path)):
                    init(layer)


@dataclasses.dataclass(frozen=True)
class TrainableSet:
    """What a baseline trains. trainable / frozen: parameter names; reinitialised: module paths."""

    baseline: str
    trainable: tuple[str, ...]
    frozen: tuple[str, ...]
    reinitialised: tuple[str, ...]


def _under(name: str, paths: Iterable[str]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in paths)


def configure_trainable(model: nn.Module, taps: FeatureTaps, baseline: str, seed: int) -> TrainableSet:
    """Re-initialise the baseline's output layers and set `requires_grad` on every parameter.

    Returns the TrainableSet. Raises ValueError for an unknown baseline, a tap path the model
    lacks, or a backbone without a recognisable stem (full).
    """
    check_baseline(baseline)
    reinit = output_layer_paths(taps, baseline)
    reinitialise(model, taps, reinit, seed)
    if baseline == "full":
        frozen_paths = stem_and_first_stage(model)
        norms = norm_parameter_names(model)
        train = {name for name, _ in model.named_parameters()
                 if not _under(name, frozen_paths) and name not in norms}
    else:
        train = {name for name, _ in model.named_parameters() if _under(name, reinit)}
    for name, parameter in model.named_parameters():
        parameter.requires_grad_(name in train)
    names = [name for name, _ in model.named_parameters()]
    return TrainableSet(baseline, tuple(n for n in names if n in train),
                        tuple(n for n in names if n not in train), tuple(reinit))


def set_training_modes(model: nn.Module, baseline: str) -> None:
    """`model.train()`, then eval mode where nothing may change: normalisation layers (frozen
    statistics), and for the frozen-body baselines the whole backbone (the RPN and RoI heads must
    stay in training mode: that is what makes torchvision compute their losses)."""
    model.train()
    for module in model.modules():
        if isinstance(module, NORM_TYPES):
            module.eval()
    if baseline in FROZEN_BODY_BASELINES:
        model.backbone.eval()
