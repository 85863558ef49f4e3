import torch

from night_pipeline.models import PatchGANDiscriminator, init_weights, patchgan_receptive_field


def test_receptive_field_is_70_for_three_layers():
    assert patchgan_receptive_field(3) == 70
    assert patchgan_receptive_field(1) == 16
    assert patchgan_receptive_field(0) == 7


def test_one_logit_sees_a_70x70_window():
    torch.manual_seed(0)
    d = init_weights(PatchGANDiscriminator(2, ndf=4, n_layers=3)).eval()
    x = torch.randn(1, 2, 160, 160, requires_grad=True)
    out = d(x)
    out[0, 0, out.shape[2] // 2, out.shape[3] // 2].backward()
    support = (x.grad.abs().sum(dim=(0, 1)) > 0).nonzero()
    rows = support[:, 0].max() - support[:, 0].min() + 1
    cols = support[:, 1].max() - support[:, 1].min() + 1
    assert (int(rows), int(cols)) == (70, 70)


def test_conditional_input_and_patch_map_shape():
    d = PatchGANDiscriminator(in_channels=2, ndf=4)
    assert d(torch.randn(2, 2, 128, 128)).shape == (2, 1, 14, 14)
    assert d.receptive_field == 70
