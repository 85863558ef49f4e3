"""Benchmark: one patch-pix2pix training step (G forward, D update, G update) at the thesis configuration.

Compares the project's step (``night_pipeline.translation.pix2pix_trainer.Pix2PixTrainer.train_step``) with a
plain, reference-faithful version of the same networks and losses written below in the structure of the
reference implementation (junyanz/pytorch-CycleGAN-and-pix2pix: ``UnetSkipConnectionBlock``,
``NLayerDiscriminator``, ``GANLoss``, ``Pix2PixModel`` with ``set_input`` / ``forward`` / ``backward_D`` with
``fake.detach()`` / ``backward_G`` / ``set_requires_grad`` / ``optimize_parameters``, default Adam).

Both start from the same weights and, per step, the same inputs and dropout seed; the losses of the first
steps are compared (they must agree within float tolerance), then baseline and optimised runs alternate in
rounds so that noise from a shared CPU hits both. Also: batch 16 the same way, and converted patches per
second at inference (reference: batch 1 under ``no_grad``; project: ``PatchPix2Pix.convert``). The torch
thread count is fixed and recorded. Prints a table and writes ``benchmarks/results/pix2pix_step.json``.

    nice -n 5 python benchmarks/pix2pix_step.py            # default: 1 thread, batch 1 and 16
    nice -n 5 python benchmarks/pix2pix_step.py --quick    # fewer rounds
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from night_pipeline.translation import PatchPix2Pix
from night_pipeline.translation.pix2pix_trainer import Pix2PixConfig, Pix2PixTrainer

RESULT = Path(__file__).resolve().parent / "results" / "pix2pix_step.json"


# ------------------------------------------------------------------------------------------------------------
# Reference-faithful baseline (structure of the reference implementation; BatchNorm, no bias before it)
# ------------------------------------------------------------------------------------------------------------
class UnetSkipConnectionBlock(nn.Module):
    def __init__(
        self,
        outer_nc,
        inner_nc,
        input_nc=None,
        submodule=None,
        outermost=False,
        innermost=False,
        norm_layer=nn.BatchNorm2d,
        use_dropout=False,
    ):
        super().__init__()
        self.outermost = outermost
        use_bias = norm_layer == nn.InstanceNorm2d
        if input_nc is None:
            input_nc = outer_nc
        downconv = nn.Conv2d(input_nc, inner_nc, kernel_size=4, stride=2, padding=1, bias=use_bias)
        downrelu = nn.LeakyReLU(0.2, True)
        downnorm = norm_layer(inner_nc)
        uprelu = nn.ReLU(True)
        upnorm = norm_layer(outer_nc)
        if outermost:
            upconv = nn.ConvTranspose2d(inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1)
            model = [downconv] + [submodule] + [uprelu, upconv, nn.Tanh()]
        elif innermost:
            upconv = nn.ConvTranspose2d(inner_nc, outer_nc, kernel_size=4, stride=2, padding=1, bias=use_bias)
            model = [downrelu, downconv] + [uprelu, upconv, upnorm]
        else:
            upconv = nn.ConvTranspose2d(
                inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1, bias=use_bias
            )
            down = [downrelu, downconv, downnorm]
            up = [uprelu, upconv, upnorm]
            model = down + [submodule] + up + ([nn.Dropout(0.5)] if use_dropout else [])
        self.model = nn.Sequential(*model)

    def forward(self, x):
        if self.outermost:
            return self.model(x)
        return torch.cat([x, self.model(x)], 1)


class RefUnetGenerator(nn.Module):
    def __init__(self, input_nc, output_nc, num_downs, ngf=64, norm_layer=nn.BatchNorm2d, use_dropout=False):
        super().__init__()
        block = UnetSkipConnectionBlock(
            ngf * 8, ngf * 8, submodule=None, norm_layer=norm_layer, innermost=True
        )
        for _ in range(num_downs - 5):
            block = UnetSkipConnectionBlock(
                ngf * 8, ngf * 8, submodule=block, norm_layer=norm_layer, use_dropout=use_dropout
            )
        block = UnetSkipConnectionBlock(ngf * 4, ngf * 8, submodule=block, norm_layer=norm_layer)
        block = UnetSkipConnectionBlock(ngf * 2, ngf * 4, submodule=block, norm_layer=norm_layer)
        block = UnetSkipConnectionBlock(ngf, ngf * 2, submodule=block, norm_layer=norm_layer)
        self.model = UnetSkipConnectionBlock(
            output_nc, ngf, input_nc=input_nc, submodule=block, outermost=True, norm_layer=norm_layer
        )

    def forward(self, x):
        return self.model(x)


class NLayerDiscriminator(nn.Module):
    def __init__(self, input_nc, ndf=64, n_layers=3, norm_layer=nn.BatchNorm2d):
        super().__init__()
        use_bias = norm_layer == nn.InstanceNorm2d
        kw, padw = 4, 1
        sequence = [nn.Conv2d(input_nc, ndf, kernel_size=kw, stride=2, padding=padw), nn.LeakyReLU(0.2, True)]
        nf_mult = 1
        for n in range(1, n_layers):
            nf_mult_prev, nf_mult = nf_mult, min(2**n, 8)
            sequence += [
                nn.Conv2d(
                    ndf * nf_mult_prev, ndf * nf_mult, kernel_size=kw, stride=2, padding=padw, bias=use_bias
                ),
                norm_layer(ndf * nf_mult),
                nn.LeakyReLU(0.2, True),
            ]
        nf_mult_prev, nf_mult = nf_mult, min(2**n_layers, 8)
        sequence += [
            nn.Conv2d(
                ndf * nf_mult_prev, ndf * nf_mult, kernel_size=kw, stride=1, padding=padw, bias=use_bias
            ),
            norm_layer(ndf * nf_mult),
            nn.LeakyReLU(0.2, True),
        ]
        sequence += [nn.Conv2d(ndf * nf_mult, 1, kernel_size=kw, stride=1, padding=padw)]
        self.model = nn.Sequential(*sequence)

    def forward(self, x):
        return self.model(x)


class GANLoss(nn.Module):
    def __init__(self, gan_mode="vanilla", target_real_label=1.0, target_fake_label=0.0):
        super().__init__()
        self.register_buffer("real_label", torch.tensor(target_real_label))
        self.register_buffer("fake_label", torch.tensor(target_fake_label))
        self.loss = nn.BCEWithLogitsLoss()

    def get_target_tensor(self, prediction, target_is_real):
        target = self.real_label if target_is_real else self.fake_label
        return target.expand_as(prediction)

    def __call__(self, prediction, target_is_real):
        return self.loss(prediction, self.get_target_tensor(prediction, target_is_real))


class RefPix2PixModel:
    def __init__(self, ngf=64, ndf=64, num_downs=7, lr=2e-4, beta1=0.5, lambda_l1=100.0):
        self.netG = RefUnetGenerator(1, 1, num_downs, ngf, use_dropout=True)
        self.netD = NLayerDiscriminator(2, ndf, 3)
        self.criterionGAN = GANLoss("vanilla")
        self.criterionL1 = nn.L1Loss()
        self.lambda_L1 = lambda_l1
        self.optimizer_G = torch.optim.Adam(self.netG.parameters(), lr=lr, betas=(beta1, 0.999))
        self.optimizer_D = torch.optim.Adam(self.netD.parameters(), lr=lr, betas=(beta1, 0.999))
        self.netG.train()
        self.netD.train()

    def set_input(self, a, b):
        self.real_A, self.real_B = a, b

    def forward(self):
        self.fake_B = self.netG(self.real_A)

    def backward_D(self):
        fake_AB = torch.cat((self.real_A, self.fake_B), 1)
        pred_fake = self.netD(fake_AB.detach())
        self.loss_D_fake = self.criterionGAN(pred_fake, False)
        real_AB = torch.cat((self.real_A, self.real_B), 1)
        pred_real = self.netD(real_AB)
        self.loss_D_real = self.criterionGAN(pred_real, True)
        self.loss_D = (self.loss_D_fake + self.loss_D_real) * 0.5
        self.loss_D.backward()

    def backward_G(self):
        fake_AB = torch.cat((self.real_A, self.fake_B), 1)
        pred_fake = self.netD(fake_AB)
        self.loss_G_GAN = self.criterionGAN(pred_fake, True)
        self.loss_G_L1 = self.criterionL1(self.fake_B, self.real_B) * self.lambda_L1
        self.loss_G = self.loss_G_GAN + self.loss_G_L1
        self.loss_G.backward()

    @staticmethod
    def set_requires_grad(nets, requires_grad=False):
        for net in nets if isinstance(nets, list) else [nets]:
            for param in net.parameters():
                param.requires_grad = requires_grad

    def optimize_parameters(self):
        self.forward()
        self.set_requires_grad(self.netD, True)
        self.optimizer_D.zero_grad()
        self.backward_D()
        self.optimizer_D.step()
        self.set_requires_grad(self.netD, False)
        self.optimizer_G.zero_grad()
        self.backward_G()
        self.optimizer_G.step()

    def losses(self):
        return {
            "loss_D": self.loss_D.item(),
            "loss_D_real": self.loss_D_real.item(),
            "loss_D_fake": self.loss_D_fake.item(),
            "loss_G": self.loss_G.item(),
            "loss_G_GAN": self.loss_G_GAN.item(),
            "loss_G_L1": self.loss_G_L1.item(),
        }


# ------------------------------------------------------------------------------------------------------------
def make_pair(batch: int, size: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A synthetic night/day patch pair in [-1, 1]: a bright sign on a textured background, dark at night."""
    g = torch.Generator().manual_seed(seed)
    day = torch.rand(batch, 1, size, size, generator=g) * 0.4 - 0.2
    day[:, :, size // 4 : 3 * size // 4, size // 4 : 3 * size // 4] += 0.8
    night = (day + 1) * 0.2 - 1 + torch.randn(batch, 1, size, size, generator=g) * 0.02
    return night.clamp(-1, 1), day.clamp(-1, 1)


def build_pair(ngf: int, ndf: int, seed: int) -> tuple[RefPix2PixModel, Pix2PixTrainer]:
    trainer = Pix2PixTrainer(Pix2PixConfig(depth=7, ngf=ngf, ndf=ndf, seed=seed), "cpu")
    ref = RefPix2PixModel(ngf, ndf)
    ref.netG.load_state_dict(trainer.G.state_dict(), strict=True)  # same module structure, same keys
    ref.netD.load_state_dict(trainer.D.state_dict(), strict=True)
    for m in (ref.netG, ref.netD):  # the reference keeps the default (contiguous) layout
        m.to(memory_format=torch.contiguous_format)
    return ref, trainer


def ref_step(ref: RefPix2PixModel, a, b) -> dict[str, float]:
    ref.set_input(a, b)
    ref.optimize_parameters()
    return ref.losses()


def opt_step(trainer: Pix2PixTrainer, a, b) -> dict[str, float]:
    return {k: float(v) for k, v in trainer.train_step(trainer.prepare(a), trainer.prepare(b)).items()}


def compare_losses(batch: int, ngf: int, ndf: int, steps: int, seed: int) -> dict:
    ref, trainer = build_pair(ngf, ndf, seed)
    rows = []
    for step in range(steps):
        a, b = make_pair(batch, 128, seed + step)
        torch.manual_seed(1000 + step)
        lr_ = ref_step(ref, a, b)
        torch.manual_seed(1000 + step)
        lo = opt_step(trainer, a, b)
        rows.append({"step": step, "reference": lr_, "optimised": lo})
    max_abs = max(abs(r["reference"][k] - r["optimised"][k]) for r in rows for k in r["reference"])
    max_rel = max(
        abs(r["reference"][k] - r["optimised"][k]) / max(abs(r["reference"][k]), 1e-12)
        for r in rows
        for k in r["reference"]
    )
    return {
        "steps": rows,
        "max_abs_diff": max_abs,
        "max_rel_diff": max_rel,
        "within_tolerance": bool(max_rel < 1e-3 or max_abs < 1e-4),
        "tolerance": "rel 1e-3 or abs 1e-4",
    }


def time_steps(fn, n: int) -> tuple[float, float]:
    """Iterations per second by wall clock and by this process's CPU time (less sensitive to other users)."""
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - w0), n / (time.process_time() - c0)


def interleaved(variants: dict, rounds: int, iters: int) -> dict[str, dict[str, list[float]]]:
    """Run every variant ``iters`` times per round, alternating the order from round to round."""
    names = list(variants)
    rates = {k: {"wall": [], "cpu": []} for k in names}
    for r in range(rounds):
        for k in names if r % 2 == 0 else names[::-1]:
            wall, cpu = time_steps(variants[k], iters)
            rates[k]["wall"].append(wall)
            rates[k]["cpu"].append(cpu)
    return rates


def bench_training(
    batch: int, ngf: int, ndf: int, rounds: int, iters: int, warmup: int, seed: int, with_channels_last: bool
) -> dict:
    ref, trainer = build_pair(ngf, ndf, seed)
    a, b = make_pair(batch, 128, seed)
    variants = {
        "reference": functools.partial(ref_step, ref, a, b),
        "optimised": functools.partial(opt_step, trainer, a, b),
    }
    if with_channels_last:
        cl = Pix2PixTrainer(Pix2PixConfig(depth=7, ngf=ngf, ndf=ndf, seed=seed, channels_last=True), "cpu")
        variants["optimised+channels_last"] = functools.partial(opt_step, cl, a, b)
    for _ in range(warmup):
        for fn in variants.values():
            fn()
    rates = interleaved(variants, rounds, iters)
    out = {"batch": batch, "rounds": rounds, "iters_per_round": iters, "rounds_it_per_s": rates}
    for clock in ("wall", "cpu"):
        med = {k: statistics.median(v[clock]) for k, v in rates.items()}
        out[f"{clock}_it_per_s"] = med
        out[f"{clock}_speedup"] = {k: med[k] / med["reference"] for k in med if k != "reference"}
    return out


def bench_inference(ngf: int, n_patches: int, rounds: int, seed: int) -> dict:
    ref, trainer = build_pair(ngf, 8, seed)
    rng = np.random.default_rng(seed)
    patches = rng.integers(0, 256, size=(n_patches, 128, 128), dtype=np.uint8)
    translator = PatchPix2Pix({"image_size": 128, "ngf": ngf, "ndf": 8}, device="cpu", seed=seed)
    translator.generator, translator.fitted = trainer.G, True

    def run_ref():  # reference test loop: one patch at a time, no_grad, tensor2im
        ref.netG.eval()
        with torch.no_grad():
            for p in patches:
                x = torch.from_numpy(p).float().div(127.5).sub(1)[None, None]
                y = ref.netG(x)
                ((y[0, 0].clamp(-1, 1).numpy() + 1) * 127.5).round().astype(np.uint8)

    def run_opt():
        translator.convert(patches)

    run_ref()
    run_opt()
    rates = interleaved({"reference": run_ref, "optimised": run_opt}, rounds, 1)
    med = {
        clock: {k: n_patches * statistics.median(v[clock]) for k, v in rates.items()}
        for clock in ("wall", "cpu")
    }
    same = np.abs(
        translator.convert(patches[:4]).astype(int)
        - np.stack(
            [
                (
                    (
                        ref.netG(torch.from_numpy(p).float().div(127.5).sub(1)[None, None])[0, 0]
                        .detach()
                        .clamp(-1, 1)
                        .numpy()
                        + 1
                    )
                    * 127.5
                )
                .round()
                .astype(np.uint8)
                for p in patches[:4]
            ]
        ).astype(int)
    ).max()
    return {
        "patches": n_patches,
        "rounds": rounds,
        "wall_patches_per_s": med["wall"],
        "cpu_patches_per_s": med["cpu"],
        "wall_speedup": med["wall"]["optimised"] / med["wall"]["reference"],
        "cpu_speedup": med["cpu"]["optimised"] / med["cpu"]["reference"],
        "max_pixel_diff": int(same),
        "reference": "eval mode, batch 1, no_grad",
        "optimised": "PatchPix2Pix.convert (eval, inference_mode, batch 32)",
    }


def probe_compile(ngf: int, batch: int, rounds: int = 2, iters: int = 2) -> dict:
    """Does torch.compile (inductor) speed up the U-Net's forward + backward on CPU? Compile time apart."""
    trainer = Pix2PixTrainer(Pix2PixConfig(depth=7, ngf=ngf, ndf=8, seed=0), "cpu")
    g = trainer.G.train()
    x, _ = make_pair(batch, 128, 0)

    def step(m):
        m.zero_grad(set_to_none=True)
        m(x).abs().mean().backward()

    step(g)
    compiled = torch.compile(g)
    w0, c0 = time.perf_counter(), time.process_time()
    step(compiled)
    compile_wall, compile_cpu = time.perf_counter() - w0, time.process_time() - c0
    step(compiled)
    rates = interleaved(
        {"eager": functools.partial(step, g), "compiled": functools.partial(step, compiled)}, rounds, iters
    )
    cpu = {k: statistics.median(v["cpu"]) for k, v in rates.items()}
    return {
        "what": f"U-Net forward+backward, batch {batch}, ngf {ngf}",
        "compile_wall_s": compile_wall,
        "compile_cpu_s_this_process": compile_cpu,
        "cpu_it_per_s": cpu,
        "speedup": cpu["compiled"] / cpu["eager"],
        "rounds_it_per_s": rates,
        "verdict": "used" if cpu["compiled"] > 1.05 * cpu["eager"] else "not used: no gain on CPU",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--ngf", type=int, default=64)
    parser.add_argument("--ndf", type=int, default=64)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--iters", type=int, default=4)
    parser.add_argument("--batch16-rounds", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=RESULT)
    parser.add_argument(
        "--compile-only",
        action="store_true",
        help="only probe torch.compile and add the result to an existing result file",
    )
    args = parser.parse_args()
    if args.quick:
        args.rounds, args.iters, args.batch16_rounds = 3, 2, 2
    torch.set_num_threads(args.threads)
    if args.compile_only:
        result = json.loads(args.out.read_text())
        result["torch_compile"] = probe_compile(args.ngf, 16)
        result["torch_compile"]["command"] = "nice -n 5 python benchmarks/pix2pix_step.py --compile-only"
        args.out.write_text(json.dumps(result, indent=2))
        tc = result["torch_compile"]
        print(
            f"torch.compile: compile {tc['compile_wall_s']:.0f} s wall; "
            f"eager {tc['cpu_it_per_s']['eager']:.3f} it/s, "
            f"compiled {tc['cpu_it_per_s']['compiled']:.3f} it/s (cpu clock) -> {tc['verdict']}"
        )
        return

    check = compare_losses(1, args.ngf, args.ndf, steps=3, seed=args.seed)
    check16 = compare_losses(16, args.ngf, args.ndf, steps=2, seed=args.seed)
    b1 = bench_training(
        1, args.ngf, args.ndf, args.rounds, args.iters, warmup=2, seed=args.seed, with_channels_last=True
    )
    b16 = bench_training(
        16, args.ngf, args.ndf, args.batch16_rounds, 1, warmup=1, seed=args.seed, with_channels_last=False
    )
    inf = bench_inference(args.ngf, 64, rounds=3, seed=args.seed)

    result = {
        "benchmark": "pix2pix training step (G forward, D update, G update), 128x128, 1 channel",
        "config": {
            "ngf": args.ngf,
            "ndf": args.ndf,
            "size": 128,
            "channels": 1,
            "unet_depth": 7,
            "n_layers_d": 3,
            "lambda_l1": 100,
            "lr": 2e-4,
            "beta1": 0.5,
        },
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "cpu": platform.processor() or platform.machine(),
        "device": "cpu",
        "optimisations": [
            "fused Adam (torch.optim.Adam(fused=True))",
            "discriminator requires_grad toggled only when it changes",
        ],
        "loss_check_batch1": check,
        "loss_check_batch16": check16,
        "batch1": b1,
        "batch16": b16,
        "inference": inf,
        "command": "nice -n 5 python benchmarks/pix2pix_step.py" + (" --quick" if args.quick else ""),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(args.out)

    print(f"pix2pix step, 128x128x1, ngf {args.ngf}, ndf {args.ndf}, torch threads {torch.get_num_threads()}")
    print(f"{'case':<34}{'clock':>6}{'reference':>11}{'optimised':>11}{'ratio':>7}")
    for label, res in (("batch 1 (it/s)", b1), ("batch 16 (it/s)", b16)):
        for clock in ("wall", "cpu"):
            med = res[f"{clock}_it_per_s"]
            print(
                f"{label:<34}{clock:>6}{med['reference']:>11.3f}{med['optimised']:>11.3f}"
                f"{med['optimised'] / med['reference']:>7.2f}"
            )
    for clock in ("wall", "cpu"):
        med = b1[f"{clock}_it_per_s"]
        print(
            f"{'batch 1, optimised+channels_last':<34}{clock:>6}{med['reference']:>11.3f}"
            f"{med['optimised+channels_last']:>11.3f}"
            f"{med['optimised+channels_last'] / med['reference']:>7.2f}"
        )
    for clock in ("wall", "cpu"):
        med = inf[f"{clock}_patches_per_s"]
        print(
            f"{'inference (patches/s)':<34}{clock:>6}{med['reference']:>11.2f}{med['optimised']:>11.2f}"
            f"{med['optimised'] / med['reference']:>7.2f}"
        )
    print(
        f"losses agree: batch 1 max rel diff {check['max_rel_diff']:.2e} (abs {check['max_abs_diff']:.2e}), "
        f"batch 16 max rel diff {check16['max_rel_diff']:.2e}; "
        f"inference max pixel diff {inf['max_pixel_diff']}"
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
