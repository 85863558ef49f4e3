"""Saliency maps of the pose regressor: Integrated Gradients smoothed by SmoothGrad (captum).

Integrated Gradients integrates the gradient from a *black image* to the input in ``n_steps``
steps (40 in the study). Black is taken before standardisation: the baseline is the standardised
value of a 0 pixel, ``(0 - mean) / std`` per channel, not zeros (zeros after standardisation are
the dataset's mean grey — the value masked pixels get). ``NoiseTunnel`` averages the attributions
of ``nt_samples`` (35) noisy copies of the input, noise sigma = ``noise_fraction`` (10 %) of the
input's range (max - min of the standardised crop). The model is in eval mode (BatchNorm running
statistics, no dropout); ``internal_batch_size`` bounds how many interpolated images go through
the network at once.

IG attributes one scalar, so each 7-d output is reduced:

* **position**: the component of the predicted displacement from the training-mean position along
  the true displacement, ``<x_hat - x_mean, u>`` with ``u = (x_true - x_mean) / ||x_true - x_mean||``
  — how far the network moves its answer from "the average place" towards the right place (an
  absolute quantity like ``||x_hat||`` would depend on where the world origin is);
* **rotation**: the cosine between the predicted unit quaternion and the true one,
  ``<q_hat / ||q_hat||, q_true>`` (``q_true``'s sign chosen to agree with the prediction on the
  unperturbed input, as ``q`` and ``-q`` are one rotation) — how well the orientation is matched.

The convergence delta (IG's completeness gap: ``sum(attributions) - (f(x) - f(baseline))``) is
returned for every noisy sample; it is reported with the relative gap, ``|delta| / |f(x) - f(baseline)|``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from captum.attr import IntegratedGradients, NoiseTunnel
from torch import nn

from night_pipeline.training import resolve_device

TARGETS = ("position", "rotation")


class PoseScalar(nn.Module):
    """The scalar of one 7-d output that the attribution explains (see the module docstring)."""

    def __init__(self, model: nn.Module, target: str, truth: torch.Tensor, reference_position: torch.Tensor):
        super().__init__()
        if target not in TARGETS:
            raise ValueError(f"saliency target {target!r} is not one of {TARGETS}")
        self.model, self.target = model, target
        truth = torch.as_tensor(truth, dtype=torch.float32)
        ref = torch.as_tensor(reference_position, dtype=torch.float32)
        d = truth[:3] - ref
        self.register_buffer("direction", d / d.norm().clamp_min(1e-9))
        self.register_buffer("reference", ref)
        self.register_buffer("quaternion", truth[3:7] / truth[3:7].norm())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.model(x)
        if self.target == "position":
            return (out[:, :3] - self.reference) @ self.direction
        q = out[:, 3:7] / out[:, 3:7].norm(dim=1, keepdim=True).clamp_min(1e-9)
        return q @ self.quaternion


@dataclass
class SaliencyResult:
    attributions: np.ndarray  # (C, H, W), signed
    saliency: np.ndarray  # (H, W): |attributions| summed over channels
    delta_abs_mean: float
    delta_abs_max: float
    delta_relative: float  # mean |delta| / |f(x) - f(baseline)|
    output: float  # f(x)
    baseline_output: float  # f(baseline)


@dataclass(frozen=True)
class SaliencyConfig:
    """Integrated Gradients over ``n_steps`` (in batches of ``internal_batch_size``), averaged by
    SmoothGrad over ``nt_samples`` noisy copies (sigma: ``noise_fraction`` of the input's range)."""

    n_steps: int = 40
    nt_samples: int = 35
    noise_fraction: float = 0.10
    internal_batch_size: int = 32
    seed: int = 0


def attribute(
    scalar: PoseScalar,
    image: torch.Tensor,
    black_value: np.ndarray,
    config: SaliencyConfig = SaliencyConfig(),  # noqa: B008  (frozen: a shared default is safe)
    device: str | None = None,
) -> SaliencyResult:
    """Integrated Gradients + SmoothGrad map of ``scalar`` (one pose output of its model) at one
    standardised input ``image`` ``(C, H, W)``, against the all-black input (``black_value`` per
    channel). A rotation target's quaternion is first turned to the prediction's hemisphere."""
    dev = resolve_device(device)
    model = scalar.model.eval().to(dev)
    x = image.unsqueeze(0).to(dev) if image.dim() == 3 else image.to(dev)
    baseline = torch.as_tensor(np.asarray(black_value, np.float32), device=dev).view(1, -1, 1, 1).expand_as(x)
    if scalar.target == "rotation":
        with torch.no_grad():
            q = model(x)[0, 3:7].cpu()
        if float(q @ scalar.quaternion) < 0:
            scalar.quaternion.neg_()
    scalar = scalar.to(dev).eval()
    with torch.no_grad():
        fx, fb = float(scalar(x)[0]), float(scalar(baseline.contiguous())[0])
    sigma = float(config.noise_fraction) * float(x.max() - x.min())
    torch.manual_seed(config.seed)
    method = NoiseTunnel(IntegratedGradients(scalar))
    attr, delta = method.attribute(
        x,
        nt_type="smoothgrad",
        nt_samples=int(config.nt_samples),
        stdevs=sigma,
        baselines=baseline.contiguous(),
        n_steps=int(config.n_steps),
        internal_batch_size=int(config.internal_batch_size),
        return_convergence_delta=True,
    )
    attr = attr[0].detach().cpu().numpy()
    d = np.abs(delta.detach().cpu().numpy().ravel())
    model.to("cpu")
    return SaliencyResult(
        attributions=attr,
        saliency=np.abs(attr).sum(0),
        delta_abs_mean=float(d.mean()),
        delta_abs_max=float(d.max()),
        delta_relative=float(d.mean() / max(abs(fx - fb), 1e-12)),
        output=fx,
        baseline_output=fb,
    )
