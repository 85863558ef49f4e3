import torch
from torch import nn

from night_pipeline.localization.baselines import mean_pose
from night_pipeline.localization.data import FrameInputs, FrameSource, PoseFrameDataset
from night_pipeline.localization.regressor import PoseRegressor
from night_pipeline.localization.train import TrainConfig, predict_poses, train_regressor
from night_pipeline.training import RunOptions


def _setup(toy):
    frames = toy["frame_index"][toy["frame_index"]["traversal"] == "day_1"]
    source = FrameSource(toy["root"], masks=toy["masks"])
    ds = PoseFrameDataset(
        frames, source, FrameInputs([120.0], [60.0], 32, 24, masked=True), train=True, seed=0
    )
    torch.manual_seed(0)
    trunk = nn.Sequential(
        nn.Conv2d(1, 8, 3, stride=2), nn.BatchNorm2d(8), nn.ReLU(), nn.AdaptiveAvgPool2d(1), nn.Flatten()
    )  # a tiny backbone under the real head keeps the test fast
    model = PoseRegressor(trunk, 8, fc_units=16)
    model.set_output_affine(mean_pose(ds.poses).tolist(), [2.0, 2.0, 1.0, 0.1, 0.1, 0.1, 0.1])
    return ds, model


def test_two_epoch_run_resumes_to_the_same_state(toy, tmp_path):
    config = TrainConfig(epochs=2, batch_size=4, steps_per_epoch=2, lr=1e-3, seed=5)
    ds, model = _setup(toy)
    straight, loss_a, hist_a = train_regressor(model, ds, config, RunOptions(tmp_path / "a", progress=False))

    ds, model = _setup(toy)
    _, _, hist_first = train_regressor(
        model, ds, config, RunOptions(tmp_path / "b", stop_after_epochs=1, progress=False)
    )
    assert len(hist_first) == 1 and (tmp_path / "b" / "last.pt").exists()
    # a checkpoint of the earlier format (its optimiser state under "optimiser") resumes too
    state = torch.load(tmp_path / "b" / "last.pt", weights_only=False)
    state["optimiser"] = state.pop("optimizer")
    torch.save(state, tmp_path / "b" / "last.pt")
    ds, model = _setup(toy)  # a fresh process: new model, same checkpoint folder
    resumed, loss_b, hist_b = train_regressor(model, ds, config, RunOptions(tmp_path / "b", progress=False))

    assert [h["epoch"] for h in hist_b] == [1, 2]
    sa, sb = straight.state_dict(), resumed.state_dict()
    assert sa.keys() == sb.keys()
    for k in sa:
        assert torch.equal(sa[k], sb[k]), k
    assert torch.equal(loss_a.s_x, loss_b.s_x) and torch.equal(loss_a.s_q, loss_b.s_q)
    assert abs(float(loss_a.s_x.detach()) - 0.6) > 1e-4  # learned (float32 0.6 is 0.6000000238)
    assert hist_a[-1]["loss"] == hist_b[-1]["loss"]
    assert not straight.training
    pred, frac = predict_poses(straight, ds, batch_size=5)
    assert pred.shape == (len(ds), 7) and frac.shape == (len(ds),)
    assert torch.allclose(torch.from_numpy(pred[:, 3:]).norm(dim=1), torch.ones(len(ds), dtype=torch.float64))


def test_checkpoint_of_another_configuration_is_not_resumed(toy, tmp_path):
    """A run of configuration B beside a half-finished checkpoint of A starts from epoch 0 and
    ends exactly as B alone does (resuming A would carry A's first epoch into B's history)."""
    a = TrainConfig(epochs=2, batch_size=4, steps_per_epoch=2, lr=1e-3, seed=5)
    b = TrainConfig(epochs=2, batch_size=4, steps_per_epoch=2, lr=2e-4, seed=5)
    ds, model = _setup(toy)
    train_regressor(model, ds, a, RunOptions(tmp_path / "shared", stop_after_epochs=1, progress=False))
    ds, model = _setup(toy)
    alone, _, fresh = train_regressor(model, ds, b, RunOptions(tmp_path / "alone", progress=False))
    ds, model = _setup(toy)
    beside, _, hist = train_regressor(model, ds, b, RunOptions(tmp_path / "shared", progress=False))
    assert [h["epoch"] for h in hist] == [1, 2]
    assert [h["loss"] for h in hist] == [h["loss"] for h in fresh]
    for key, value in alone.state_dict().items():
        assert torch.equal(value, beside.state_dict()[key]), key


def test_batchnorm_recalibration(toy):
    from night_pipeline.localization.train import recalibrate_batchnorm

    ds, model = _setup(toy)
    bn = model.head[1]
    rng_before = torch.get_rng_state()
    recalibrate_batchnorm(model, ds, (3, 4))
    assert torch.equal(torch.get_rng_state(), rng_before)
    assert bn.momentum == 0.01 and int(bn.num_batches_tracked) == 3 and not model.training
    assert float(bn.running_mean.abs().sum()) > 0  # no longer the initial zeros
    weights = {
        k: v.clone() for k, v in model.state_dict().items() if "running" not in k and "num_batches" not in k
    }
    recalibrate_batchnorm(model, ds, (3, 4))
    assert all(torch.equal(v, model.state_dict()[k]) for k, v in weights.items())


def test_a_rerun_resumed_from_the_finished_checkpoint_gives_the_same_model(toy, tmp_path):
    """A second ``kedro run`` finds the last epoch's checkpoint and trains nothing; BatchNorm is
    then recalibrated on the last epoch's crops, as in the first run (not on epoch 0's: the rerun's
    poses were tens of metres off)."""
    config = TrainConfig(
        epochs=2, batch_size=4, steps_per_epoch=2, lr=1e-3, seed=5, bn_recalibration_batches=2
    )
    ds, model = _setup(toy)
    first, _, _ = train_regressor(model, ds, config, RunOptions(tmp_path / "c", progress=False))
    ds, model = _setup(toy)  # a fresh process
    again, _, history = train_regressor(model, ds, config, RunOptions(tmp_path / "c", progress=False))
    assert [h["epoch"] for h in history] == [1, 2]  # from the checkpoint: nothing trained
    for k, v in first.state_dict().items():
        assert torch.equal(v, again.state_dict()[k]), k
