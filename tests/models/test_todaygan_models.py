import pytest
import torch

from night_pipeline.models import LuminanceGradientDiscriminator, TwoDomainGenerator, init_weights


def test_two_domain_generator_shapes_and_range():
    torch.manual_seed(0)
    g = init_weights(TwoDomainGenerator(channels=1, ngf=4, n_blocks=3))
    assert len(g.encoders[0].model) > 0 and len(g.encoders) == len(g.decoders) == 2
    x = torch.rand(2, 1, 32, 48) * 2 - 1
    for a, b in [(0, 1), (1, 0)]:
        y = g(x, a, b)
        assert y.shape == x.shape and y.abs().max() <= 1
    # night->day and day->night use different networks
    assert not torch.equal(g(x, 0, 1), g(x, 1, 0))


def test_discriminator_outputs_from_several_layers_and_branches():
    d = LuminanceGradientDiscriminator(1, ndf=4, n_layers=4, n_outputs=3)
    outs = d(torch.randn(2, 1, 64, 64))
    assert len(outs) == 6  # luminance + gradient branches, 3 layers each
    assert [o.shape[-1] for o in outs[:3]] == [16, 8, 4]
    rgb = LuminanceGradientDiscriminator(3, ndf=4, n_layers=3, n_outputs=2)
    assert len(rgb(torch.randn(1, 3, 32, 32))) == 6  # + blurred colour branch


def test_gradient_branch_sees_sobel_of_luminance():
    d = LuminanceGradientDiscriminator(1, ndf=4, n_layers=2, n_outputs=1)
    ramp = torch.arange(8.0).repeat(8, 1)[None, None]  # +1 per column
    grads = d.gradients_of(ramp)
    assert torch.allclose(grads[0, 0, :, 1:-1], torch.full((8, 6), 2.0))  # Sobel/4 of slope 1 is 2
    assert torch.allclose(grads[0, 1], torch.zeros(8, 8))
    with pytest.raises(ValueError, match="1 or 3"):
        LuminanceGradientDiscriminator(2)
