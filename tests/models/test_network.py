import numpy as np
import torch

from models.network import MetricNet, NetworkConfig, fuse_for_inference
from tests.models.numpy_net import numpy_scores


def trained_ish_net(seed=0):
    torch.manual_seed(seed)
    net = MetricNet(NetworkConfig(width=16))
    net.set_standardisation(np.full(12, 0.01), np.full(12, 0.05))
    net.train()
    with torch.no_grad():  # give BatchNorm non-trivial running statistics
        for _ in range(5):
            net(torch.randn(64, 12) * 0.1)
    return net.eval()


def test_forward_pass_matches_the_numpy_reading_of_its_equations():
    # Inputs spread wide enough that the ReLUs and the skips matter (scores 0.47 to 0.80).
    net = trained_ish_net()
    x = torch.randn(100, 12) * 0.2
    out = net(x)
    assert out.shape == (100,)
    state = {k: v.numpy() for k, v in net.state_dict().items()}
    np.testing.assert_allclose(out.detach().numpy(), numpy_scores(state, x.numpy()), atol=2e-6)


def test_eight_hidden_layers_with_batchnorm_and_skips():
    net = MetricNet()
    assert len(net.linears) == 8 and len(net.norms) == 8
    assert net.linears[0].in_features == 12 and net.head.out_features == 1
    # A skip connection: zeroing layer 3's weights leaves h_3 = relu(bn(b)) + h_1, not a constant.
    net.eval()
    with torch.no_grad():
        net.linears[2].weight.zero_()
    x = torch.randn(8, 12)
    assert net(x).std() > 0


def test_eval_mode_is_deterministic_and_batch_independent():
    net = trained_ish_net()
    x = torch.randn(50, 12)
    a, b = net(x), net(x)
    assert torch.equal(a, b)
    # In eval mode a row's score does not depend on the rest of its batch.
    torch.testing.assert_close(net(x[:7]), a[:7])


def test_fused_module_equals_eval_mode():
    net = trained_ish_net(3)
    fused = fuse_for_inference(net)
    x = torch.randn(200, 12) * 0.1
    torch.testing.assert_close(fused(x), net(x), atol=1e-6, rtol=1e-5)
