import pytest
import torch

from agents.nn.mobilenet_v2 import InvertedResidual, MobileNetV2, PretrainedWeightsError
from agents.nn.weighted_batchnorm import WeightedBatchNorm2d

from agents_helpers import single_thread  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def test_structure_and_output_shape():
    net = MobileNetV2(width_mult=1.0)
    assert net.num_bottlenecks == 17
    assert net.last_channel == 1280
    assert net.features[1].conv[0][0].groups == 32  # depthwise
    out = net.eval()(torch.zeros(2, 3, 64, 96))
    assert out.shape == (2, 1280, 2, 3)
    assert net.pool(torch.zeros(2, 3, 64, 96)).shape == (2, 1280)


def test_width_multiplier_and_input_size():
    small, big = MobileNetV2(0.35), MobileNetV2(1.0)
    assert sum(p.numel() for p in small.parameters()) < 0.3 * sum(p.numel() for p in big.parameters())
    assert small.features[0][0].out_channels == 16 and big.features[0][0].out_channels == 32
    assert MobileNetV2(1.4).last_channel == 1792
    assert small.eval().pool(torch.zeros(1, 3, 88, 200)).shape == (1, 1280)
    with pytest.raises(ValueError, match="width_mult"):
        MobileNetV2(0)


def test_pretrained_weights_from_file(tmp_path):
    torch.manual_seed(0)
    src = MobileNetV2(0.5)
    state = {"module." + k: v for k, v in src.state_dict().items()}  # a DataParallel-style torchvision file
    state["module.classifier.1.weight"] = torch.zeros(1000, 1280)
    path = tmp_path / "mobilenet_v2.pth"
    torch.save({"state_dict": state}, path)
    dst = MobileNetV2(0.5)
    dst.load_pretrained(path)
    for k, v in src.state_dict().items():
        assert torch.equal(dst.state_dict()[k], v), k
    with pytest.raises(PretrainedWeightsError, match="width_mult=1.0"):
        MobileNetV2(1.0).load_pretrained(path)
    (tmp_path / "junk.pth").write_bytes(b"not a torch file")
    with pytest.raises(PretrainedWeightsError, match="cannot read"):
        dst.load_pretrained(tmp_path / "junk.pth")
    torch.save({"something": torch.zeros(1)}, tmp_path / "other.pth")
    with pytest.raises(PretrainedWeightsError, match="lacks"):
        dst.load_pretrained(tmp_path / "other.pth")


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 1e-4)])
def test_weighted_batchnorm_equals_duplicated_batch(dtype, tol):
    torch.manual_seed(0)
    a, b = WeightedBatchNorm2d(4).to(dtype), WeightedBatchNorm2d(4).to(dtype)
    with torch.no_grad():
        a.weight.normal_()
        a.bias.normal_()
    b.load_state_dict(a.state_dict())
    x = (torch.randn(5, 4, 3, 6, dtype=dtype) * 2 + 3).requires_grad_()
    mult = torch.tensor([1, 3, 2, 1, 4])
    idx = torch.repeat_interleave(torch.arange(5), mult)
    upstream = torch.randn(int(mult.sum()), 4, 3, 6, dtype=dtype)
    y_dup = a(x[idx])
    (y_dup * upstream).sum().backward()
    grads_dup = [x.grad.clone(), a.weight.grad.clone(), a.bias.grad.clone()]
    x.grad = None
    y_w = b(x, mult.to(dtype))
    (y_w[idx] * upstream).sum().backward()
    grads_w = [x.grad, b.weight.grad, b.bias.grad]
    assert torch.allclose(y_dup, y_w[idx], atol=tol, rtol=tol)
    for g1, g2 in zip(grads_dup, grads_w):
        assert torch.allclose(g1, g2, atol=tol, rtol=tol)
    assert torch.allclose(a.running_mean, b.running_mean, atol=tol)
    assert torch.allclose(a.running_var, b.running_var, atol=tol)
    # In eval mode the weights are irrelevant: plain batch norm with the running statistics.
    a.eval(), b.eval()
    assert torch.allclose(a(x), b(x, mult.to(dtype)), atol=tol)


def test_inverted_residual_uses_residual_only_when_shapes_match():
    assert InvertedResidual(16, 16, 1, 6).use_residual
    assert not InvertedResidual(16, 24, 1, 6).use_residual
    assert not InvertedResidual(16, 16, 2, 6).use_residual
