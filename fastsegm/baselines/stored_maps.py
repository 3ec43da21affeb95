"""The store-features baseline's stored backbone maps (Sec. VII).

The backbone is frozen in `store_features`, so its maps of each training image are computed once
(during acquisition, in the stream setting) and the RPN and RoI heads train on them. One pass in
eval mode without autograd: per image, the maps of the transformed (normalised, resized, padded)
image, the padded and unpadded sizes, and the transformed targets. In memory by default; with a
`directory`, one weights-only torch file per image, read back at every step (for maps that do not
fit in memory: R-50-C4 maps of an 800x600 image are ~7.5 MB in float32).
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path
from typing import Any, Sequence

import torch
from torch import nn
from torchvision.models.detection.image_list import ImageList

from fastsegm.atomic import atomic_path
from fastsegm.baselines.training_step import backbone_maps, transformed_batch
from fastsegm.models.pretrain_data import training_pair

_DTYPES = {"float32": torch.float32, "float16": torch.float16, "bfloat16": torch.bfloat16}


class StoredMaps:
    """Backbone maps of a dataset's images, by dataset index.

    dtype: "float32" (exactly the maps the network computes), "float16" or "bfloat16".
    directory: None (keep in memory) or a folder for one file per image.
    `build(model, dataset, ...)` fills it and returns self; `batch(indices, device)` gives what
    the RPN and RoI heads take. Attributes after build: num_images_, bytes_ (map bytes stored).
    """

    def __init__(self, dtype: str = "float32", directory: str | os.PathLike | None = None) -> None:
        self.dtype = dtype
        self.directory = directory

    def build(self, model: nn.Module, dataset: Any, device: torch.device, progress: bool = True,
              indices: Sequence[int] | None = None) -> "StoredMaps":
        """One eval-mode backbone pass over `dataset` (of Samples); indices: which items (all)."""
        from fastsegm.progress import tqdm

        if self.dtype not in _DTYPES:
            raise ValueError(f"stored maps: dtype must be one of {sorted(_DTYPES)}, got {self.dtype!r}")
        indices = range(len(dataset)) if indices is None else indices
        self.records_: dict[int, Any] = {}
        self.bytes_ = 0
        if self.directory is not None:
            Path(self.directory).mkdir(parents=True, exist_ok=True)
        was_training = model.backbone.training
        model.backbone.eval()
        try:
            with torch.no_grad():
                for index in tqdm(indices, desc="store features", unit="img", disable=not progress,
                                  leave=False):
                    image, target = training_pair(dataset[index], False, device)
                    image_list, targets = transformed_batch(model, [image], [target])
                    maps = backbone_maps(model, image_list, trainable=False)
                    record = {
                        "maps": {name: m[0].to("cpu", _DTYPES[self.dtype]).contiguous() for name, m in maps.items()},
                        "padded": torch.tensor(image_list.tensors.shape[-2:]),
                        "size": torch.tensor(image_list.image_sizes[0]),
                        "target": {k: v.cpu() for k, v in targets[0].items() if isinstance(v, torch.Tensor)},
                    }
                    self.bytes_ += sum(m.numel() * m.element_size() for m in record["maps"].values())
                    self.records_[int(index)] = self._keep(int(index), record)
        finally:
            model.backbone.train(was_training)
        self.num_images_ = len(self.records_)
        return self

    def _keep(self, index: int, record: dict[str, Any]) -> Any:
        if self.directory is None:
            return record
        path = Path(self.directory) / f"maps_{index:07d}.pt"
        with atomic_path(path) as tmp:
            torch.save(record, tmp)
        return path

    def _record(self, index: int) -> dict[str, Any]:
        try:
            held = self.records_[int(index)]
        except (AttributeError, KeyError):
            raise ValueError(f"stored maps: image index {index} was not stored (call build first)") from None
        if isinstance(held, Path):
            return torch.load(held, map_location="cpu", weights_only=True)
        return held

    def batch(self, indices: Sequence[int], device: torch.device,
              compute_dtype: torch.dtype = torch.float32
              ) -> tuple[ImageList, "OrderedDict[str, torch.Tensor]", list[dict[str, torch.Tensor]]]:
        """(ImageList, maps (B, C, H_l, W_l) per level, transformed targets) of stored images.

        The ImageList's tensor is a zero-cost expanded placeholder of the padded batch shape:
        the RPN's anchor generator reads only its shape. Raises ValueError when the images of a
        batch were padded to different sizes (stored maps cannot be re-padded exactly).
        """
        records = [self._record(i) for i in indices]
        padded = {tuple(r["padded"].tolist()) for r in records}
        if len(padded) != 1:
            raise ValueError(f"stored maps: a batch mixes padded image sizes {sorted(padded)}; "
                             "use batch_size 1 or images of one size")
        height, width = padded.pop()
        names = list(records[0]["maps"])
        maps = OrderedDict((name, torch.stack([r["maps"][name] for r in records]).to(device, compute_dtype))
                           for name in names)
        placeholder = torch.zeros((), device=device, dtype=compute_dtype).expand(len(records), 3, height, width)
        image_list = ImageList(placeholder, [tuple(int(v) for v in r["size"].tolist()) for r in records])
        targets = [{k: v.to(device) for k, v in r["target"].items()} for r in records]
        return image_list, maps, targets
