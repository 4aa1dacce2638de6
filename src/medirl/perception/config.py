"""Configuration of the visual encoder."""

from __future__ import annotations

from pydantic import Field

from medirl.core.config import DEVICES, StrictModel


class LaneConfig(StrictModel):
    """Classical ego-lane tracker: Canny edges + probabilistic Hough inside a road region."""

    horizon_prior: float = Field(
        0.45,
        gt=0.0,
        lt=1.0,
        description="horizon row as a fraction of height when nothing is tracked yet",
    )
    roi_top_margin: float = Field(
        0.04,
        ge=0.0,
        lt=0.5,
        description="road region starts this fraction of height below the horizon",
    )
    canny_low: int = Field(50, ge=0, description="Canny lower hysteresis threshold")
    canny_high: int = Field(150, ge=1, description="Canny upper hysteresis threshold")
    hough_threshold: int = Field(12, ge=1, description="Hough accumulator votes for a segment")
    hough_min_length: float = Field(
        0.04, gt=0.0, description="shortest segment, fraction of image height"
    )
    hough_max_gap: float = Field(
        0.06, ge=0.0, description="largest gap joined into one segment, fraction of image height"
    )
    min_abs_slope: float = Field(
        0.3, gt=0.0, description="segments flatter than this |dy/dx| are not lane markings"
    )
    vp_tol: float = Field(
        0.04,
        gt=0.0,
        description="a lane marking passes this close to the vanishing point, fraction of width",
    )
    vp_gate: float = Field(
        0.06,
        gt=0.0,
        description="a vanishing point moving more than this fraction of width in one frame is "
        "rejected",
    )
    vp_smoothing: float = Field(
        0.7,
        ge=0.0,
        lt=1.0,
        description="weight of the previous vanishing point in its exponential smoothing",
    )
    cluster_tol: float = Field(
        0.08,
        gt=0.0,
        description="segments whose bottom x differ by less than this fraction of width form one "
        "line",
    )
    smoothing: float = Field(
        0.35,
        ge=0.0,
        lt=1.0,
        description="weight of the previous estimate in the exponential smoothing",
    )
    jump_tol: float = Field(
        0.25,
        gt=0.0,
        description="a line moving more than this fraction of the lane width is a new line (no "
        "smoothing)",
    )
    width_tol: float = Field(
        0.3,
        gt=0.0,
        description="a boundary changing the lane width by more than this fraction is a misfit",
    )
    max_missing: int = Field(
        10, ge=0, description="frames a side keeps its previous line when not seen"
    )
    missing_decay: float = Field(
        0.8, ge=0.0, le=1.0, description="confidence factor per frame a kept line was not seen"
    )
    prior_lane_width: float = Field(
        0.8,
        gt=0.0,
        description="lane width at the bottom row, fraction of image width, when a side was never "
        "seen",
    )
    lane_change_window: int = Field(
        5, ge=1, description="frame-to-frame steps whose median is the lateral speed"
    )
    lane_change_speed: float = Field(
        0.015,
        gt=0.0,
        description="median lateral speed (lane widths per frame) that flags a lane change; 0.015 "
        "= 0.22 lanes/s at 15 fps",
    )
    lane_change_net: float = Field(
        1.0,
        ge=0.0,
        description="net drift over the window needed, in units of window x lane_change_speed",
    )
    lane_change_hold: int = Field(
        0, ge=0, description="frames the flag stays on after the drift stops"
    )


class BrakeLightConfig(StrictModel):
    """Red, bright, brightness-anomalous pixels inside the lead vehicle's box (paper Sec. 3.1)."""

    red_hue_low: int = Field(10, ge=0, le=179, description="red is hue <= this (OpenCV hue 0-179)")
    red_hue_high: int = Field(160, ge=0, le=179, description="... or hue >= this")
    min_saturation: int = Field(
        100, ge=0, le=255, description="minimum HSV saturation of a red pixel"
    )
    min_value: int = Field(100, ge=0, le=255, description="minimum HSV value of a red pixel")
    anomaly_k: float = Field(
        3.0,
        ge=0.0,
        description="lit when V exceeds a running mean by k running stds (see brake_lights.py)",
    )
    std_floor: float = Field(
        12.0, ge=0.0, description="smallest std (V units) of a vehicle's unlit lamp brightness"
    )
    bright_value: int = Field(
        200,
        ge=0,
        le=255,
        description="red pixels at least this bright (V) and brighter than the body mean are lit "
        "whatever the history",
    )
    running_rate: float = Field(
        0.2,
        gt=0.0,
        le=1.0,
        description="exponential update rate of a vehicle's brightness statistics",
    )
    min_area: float = Field(
        0.01,
        ge=0.0,
        description="lit area needed, fraction of the box area (lamps are 2-7% of a rear view)",
    )
    min_box_px: int = Field(
        24,
        ge=1,
        description="boxes lower than this are enlarged by pixel replication before the 3x3 median",
    )
    min_pixels: int = Field(2, ge=1, description="lit pixels needed whatever the box size")


class DepthConfig(StrictModel):
    """Flat-road nearness prior."""

    vehicle_min_score: float = Field(
        0.3,
        ge=0.0,
        le=1.0,
        description="detections below this score are not painted into the depth map",
    )


class PerceptionConfig(StrictModel):
    """Input size, patch grid and backend choice per role."""

    input_height: int = Field(144, ge=16, description="model input height in pixels")
    input_width: int = Field(256, ge=16, description="model input width in pixels")
    grid_rows: int = Field(12, ge=1, description="patch grid rows n")
    grid_cols: int = Field(15, ge=1, description="patch grid cols m")

    lanes: LaneConfig = Field(default_factory=LaneConfig, description="ego-lane tracker")
    brake_lights: BrakeLightConfig = Field(
        default_factory=BrakeLightConfig, description="brake-light detector"
    )
    depth: DepthConfig = Field(default_factory=DepthConfig, description="flat-road depth prior")
    lead_min_score: float = Field(
        0.3, ge=0.0, le=1.0, description="vehicles below this score cannot be the lead"
    )
    signal_min_score: float = Field(
        0.4, ge=0.0, le=1.0, description="traffic light / stop sign score for I_signal"
    )

    # learned models, batching and the cache (medirl.perception.backbones / detectors / encoder /
    # cache)
    backbone: str = Field(
        "efficientnet_lite0",
        description="scene backbone for X: efficientnet_lite0, mobilenet_v2, deeplabv3_resnet50, "
        "fcn_resnet50, or timm:<name> (any timm model's feature stage, e.g. timm:hrnet_w18)",
    )
    backbone_layer: str | None = Field(
        None,
        description="feature layer of the backbone where it has several (efficientnet_lite0: "
        "stage5 = stride 16, 112 channels; stage6, stage7, head = stride 32 with 192, 320, "
        "1280; stage3+stage5 = stage 5 with stage 3's stride-8 map pooled onto it, 152 "
        "channels; timm:<name>: a feature stage index); None = its default (timm: the stride-16 "
        "stage)",
    )
    backbone_weights: str | None = Field(
        None,
        description="backbone weights file (None: the packaged file, or torch's hub cache for "
        "full-strength backbones)",
    )
    x_channels: int = Field(
        32,
        ge=4,
        description="X channels after fixed contiguous channel-group averaging of the backbone map",
    )
    roi_bins: int = Field(
        2,
        ge=1,
        description="position-sensitive ROI bins per side k; Y and Z get x_channels / k^2 channels",
    )
    z_lambda: float = Field(
        1.2,
        ge=0.0,
        description="depth amplification lambda in Z = Y * lambda * D + Y (paper Sec. 3.1)",
    )
    detector: str = Field(
        "ssd_mobilenet_v2",
        description="object detector: ssd_mobilenet_v2, yolov3_tiny, maskrcnn_resnet50_fpn",
    )
    detector_weights: str | None = Field(
        None, description="detector weights file (None: the packaged file / hub cache)"
    )
    detector_input: list[int] | None = Field(
        None,
        min_length=2,
        max_length=2,
        description="network input [W, H] of the OpenCV detectors (None: native 300x300 / 416x416)",
    )
    detector_min_score: float = Field(
        0.3, ge=0.0, le=1.0, description="detections below this score are dropped"
    )
    keyframe_interval: int = Field(
        4,
        ge=1,
        description="run the detector every k-th frame of a video, median-flow track the boxes in "
        "between (1: every frame)",
    )
    depth_backend: str = Field(
        "flat_road",
        description="nearness D: flat_road (classical prior) or dpt (transformers DPT/MiDaS, local "
        "folder)",
    )
    depth_weights: str | None = Field(
        None, description="folder of a saved DPTForDepthEstimation model for depth_backend=dpt"
    )
    pretrained: bool = Field(
        True,
        description="load trained weights (False: random weights, only for offline tests of "
        "full-strength backends)",
    )
    blur_factor: float = Field(
        2.0,
        ge=0.0,
        description="peripheral blur sigma = blur_factor x patch size (shorter side, px) for L",
    )
    batch_size: int = Field(8, ge=1, description="frames per backbone forward")
    runtime: str = Field(
        "auto",
        pattern="^(auto|torch|onnxruntime)$",
        description="where the backbone runs: onnxruntime (CPU, exported in memory at start-up), "
        "torch (eager), auto = onnxruntime on CPU where installed, else torch "
        "(medirl.perception.runtime)",
    )
    device: str = Field(
        "cpu",
        pattern=f"^({DEVICES})$",
        description="torch device for the learned models: cpu, cuda, cuda:N",
    )
    cache_dtype: str = Field(
        "float16",
        pattern="^(float16|float32)$",
        description="dtype of H and L in the feature cache",
    )
