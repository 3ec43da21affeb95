"""Conjugate gradient for a symmetric positive definite operator, one independent run per column."""

from __future__ import annotations

from typing import Callable

import torch


def conjugate_gradient(operator: Callable[[torch.Tensor], torch.Tensor], rhs: torch.Tensor,
                       maxiter: int, tolerance: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Solve operator(x) = rhs from x = 0.

    Takes: `operator` mapping (M, k) -> (M, k) (symmetric positive definite), `rhs` (M, k),
    at most `maxiter` iterations; a column stops when its residual norm ||rhs - operator(x)|| falls
    below `tolerance`, the run when all have (docs/method.md#falkon: maxiter 20,
    tolerance 1e-7).
    Returns: (x (M, k), residual norms (iterations + 1, k), the first row being ||rhs||).
    """
    x = torch.zeros_like(rhs)
    residual = rhs.clone()
    direction = residual.clone()
    squared = (residual * residual).sum(dim=0)
    norms = [squared.sqrt()]
    active = norms[0] >= tolerance
    for _ in range(int(maxiter)):
        if not bool(active.any()):
            break
        image = operator(direction)
        curvature = (direction * image).sum(dim=0)
        # Finished columns (and a direction of zero curvature) take no step.
        step = torch.where(active & (curvature > 0), squared / curvature.clamp_min(torch.finfo(rhs.dtype).tiny),
                           torch.zeros_like(squared))
        x.addcmul_(direction, step.unsqueeze(0))
        residual.addcmul_(image, step.unsqueeze(0), value=-1.0)
        new_squared = (residual * residual).sum(dim=0)
        norms.append(new_squared.sqrt())
        active = active & (norms[-1] >= tolerance)
        ratio = torch.where(active, new_squared / squared.clamp_min(torch.finfo(rhs.dtype).tiny),
                            torch.zeros_like(squared))
        direction = residual + direction * ratio.unsqueeze(0)
        squared = new_squared
    return x, torch.stack(norms)
