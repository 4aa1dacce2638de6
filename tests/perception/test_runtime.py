"""The backbone's runtimes: ONNX Runtime gives eager torch's features to float32 round-off."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from medirl.perception.backbones import build_backbone
from medirl.perception.config import PerceptionConfig
from medirl.perception.encoder import Encoder, config_hash
from medirl.perception.runtime import OnnxBackbone, resolve_runtime

pytest.importorskip("onnxruntime")


@pytest.mark.parametrize("name, layer", [("efficientnet_lite0", None), ("efficientnet_lite0", "head"),
                                         ("mobilenet_v2", None)])
def test_onnx_backbone_matches_eager_torch(name, layer):
    torch.manual_seed(0)
    net = build_backbone(name, pretrained=name == "efficientnet_lite0", layer=layer)
    onnx = OnnxBackbone(net, (96, 160))
    x = torch.randn(3, 3, 96, 160, generator=torch.Generator().manual_seed(1))
    with torch.inference_mode():
        want = net(x)
    got = onnx(x.contiguous(memory_format=torch.channels_last))
    assert got.shape == want.shape and got.dtype == torch.float32
    # measured: at most 6e-5 absolute on features up to ~20 (float32 summation order)
    torch.testing.assert_close(got, want, atol=5e-4, rtol=1e-4)
    assert (onnx.stride, onnx.native_channels, onnx.mean, onnx.std) == (net.stride, net.native_channels, net.mean, net.std)
    with pytest.raises(ValueError, match="exported for 96x160"):
        onnx(torch.zeros(1, 3, 64, 64))


def test_encoders_on_both_runtimes_give_the_same_stack():
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (180, 320, 3), dtype=np.uint8) for _ in range(3)]
    stacks = {}
    for runtime in ("torch", "onnxruntime"):
        enc = Encoder(PerceptionConfig(runtime=runtime))
        assert isinstance(enc.backbone, OnnxBackbone) == (runtime == "onnxruntime")
        stacks[runtime] = enc.encode_images(frames)
    torch.testing.assert_close(stacks["onnxruntime"].H, stacks["torch"].H, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(stacks["onnxruntime"].L, stacks["torch"].L, atol=1e-4, rtol=1e-4)
    # the runtime is not a feature setting: both share one cache
    assert config_hash(PerceptionConfig(runtime="torch")) == config_hash(PerceptionConfig(runtime="onnxruntime"))


def test_resolve_runtime():
    assert resolve_runtime("auto", "cpu") == "onnxruntime"
    assert resolve_runtime("auto", "cuda") == "torch"
    assert resolve_runtime("torch", "cpu") == "torch"
    with pytest.raises(ValueError, match="CPU only"):
        resolve_runtime("onnxruntime", "cuda:0")
    with pytest.raises(ValueError, match="one of auto, torch, onnxruntime"):
        resolve_runtime("tensorrt", "cpu")
