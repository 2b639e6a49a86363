"""The Multi-Channel CNN (MCCNN) of the paper: a vision and an audio channel fused into the
300-d representation the Perception GWR learns from, with a 5-way emotion classifier.

Vision (3 x 64 x 64 mean face): conv 8@7x7 -> shunting conv 16@7x7 -> 2x2 max-pool -> 400.
Audio (1 x 64 x 65 log-mel): conv 16@9x9 -> conv 16@5x6 -> 2x2 max-pool -> 400.
Fusion: concat (800) -> dense 300 (the feature) -> 5 logits.

``vision="fer2013"`` replaces the paper's vision convolutions by the FER2013 mini-Xception
(:mod:`affect.perception.fer2013`, trained on 35,887 real faces): the mean face, turned grey
and scaled to [-1, 1] as that network was trained, gives its 128-d features (or its 7 logits,
``fer_output="logits"``) -> dense 400, so the fusion reads a channel that knows real faces.
The network's weights travel in the checkpoint; its batch normalisation keeps FER2013's
statistics (it stays in eval mode while the rest trains), and it is frozen unless the training
fine-tunes it.

Each channel has its own 5-way head for the channel pre-training; the joint training then
fine-tunes the channels through the fused head (the paper pre-trains vision on FABO and audio
on SAVEE, then trains the whole network on SAVEE and RAVDESS).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from affect.emotions import NUM_EMOTIONS

if TYPE_CHECKING:
    from affect.perception.fer2013 import FER2013Net

__all__ = ["FER_OUTPUTS", "MCCNN", "VISIONS", "MCCNNConfig", "ShuntingConv2d", "fer_input"]

VisionName = Literal["paper", "fer2013"]
VISIONS: tuple[VisionName, ...] = ("paper", "fer2013")
"""Vision channels: the paper's small CNN, or the FER2013 real-face network."""
FerOutput = Literal["features", "logits"]
FER_OUTPUTS: tuple[FerOutput, ...] = ("features", "logits")
"""What of the FER2013 network feeds the vision dense layer."""


@dataclass(frozen=True)
class MCCNNConfig:
    """Architecture of the MCCNN (the paper's sizes by default)."""

    vision: VisionName = "paper"
    """Vision channel: ``paper`` (the paper's convolutions, trained here) or ``fer2013`` (the
    FER2013 mini-Xception, trained on real faces)."""
    fer_output: FerOutput = "features"
    """With ``vision="fer2013"``: its 128-d ``features`` or its 7 ``logits`` into the fusion."""
    face_size: int = 64
    """Side of the RGB face input."""
    n_mels: int = 64
    """Mel bins of the audio input."""
    mel_frames: int = 65
    """Spectrogram frames of the audio input."""
    vision_filters: tuple[int, int] = (8, 16)
    """Filters of the two vision convolutions."""
    vision_kernels: tuple[int, int] = (7, 7)
    """Kernel sides of the two vision convolutions."""
    audio_filters: tuple[int, int] = (16, 16)
    """Filters of the two audio convolutions."""
    audio_kernels: tuple[tuple[int, int], tuple[int, int]] = ((9, 9), (5, 6))
    """Kernels of the two audio convolutions."""
    channel_dense: int = 400
    """Dense units closing each channel."""
    feature_dim: int = 300
    """Units of the fused dense layer: the feature vector."""
    shunting_decay: float = 0.5
    """Passive decay of the shunting neurons."""
    learnable_decay: bool = False
    """Train the decay (one per filter) instead of fixing it."""
    dropout: float = 0.5
    """Dropout before each dense layer during training."""
    n_classes: int = NUM_EMOTIONS
    """Emotions."""

    def __post_init__(self) -> None:
        if self.vision not in VISIONS:
            raise ValueError(f"unknown vision channel {self.vision!r}; use {' or '.join(VISIONS)}")
        if self.fer_output not in FER_OUTPUTS:
            raise ValueError(
                f"unknown fer_output {self.fer_output!r}; use {' or '.join(FER_OUTPUTS)}"
            )
        if self.vision == "fer2013" and self.face_size != 64:
            raise ValueError(f"the FER2013 network reads 64x64 faces, not {self.face_size}")


class ShuntingConv2d(nn.Module):
    """Convolution with shunting inhibition: relu(W_e * x) / (decay + relu(W_i * x)).

    The inhibitory filters divide the excitatory response, which makes the filters robust to
    contrast and small geometric distortions (Fregnac et al.; Barros et al.). Both filter banks
    live in one convolution of ``2 * out_ch`` filters (excitatory first), one call instead of
    two, which is about 1.5 times faster on a CPU.
    """

    decay: Tensor

    def __init__(
        self,
        in_ch: int,
        out_ch: int,
        kernel: int | tuple[int, int],
        decay: float = 0.5,
        learnable_decay: bool = False,
    ) -> None:
        super().__init__()
        if decay <= 0:
            raise ValueError(f"shunting decay must be positive, got {decay}")
        self.out_channels = out_ch
        self.conv = nn.Conv2d(in_ch, 2 * out_ch, kernel)
        d = torch.full((1, out_ch, 1, 1), float(decay))
        if learnable_decay:
            self.decay = nn.Parameter(d)
        else:
            self.register_buffer("decay", d)

    def forward(self, x: Tensor) -> Tensor:
        """Shunted feature maps."""
        exc, inh = self.conv(x).split(self.out_channels, dim=1)
        # The clamp keeps a learnt decay from reaching zero (division by a zero inhibition).
        return F.relu(exc) / (self.decay.clamp_min(1e-3) + F.relu(inh))


def fer_input(faces: Tensor) -> Tensor:
    """RGB faces in [0, 1] (N x 3 x 64 x 64) -> the FER2013 network's input: grey (ITU-R
    BT.601 weights, as OpenCV's, which its training used) scaled to [-1, 1], N x 1 x 64 x 64."""
    w = faces.new_tensor([0.299, 0.587, 0.114]).view(1, 3, 1, 1)
    return (faces * w).sum(dim=1, keepdim=True) * 2.0 - 1.0


def _flat_size(module: nn.Module, shape: tuple[int, ...]) -> int:
    with torch.no_grad():
        return int(module(torch.zeros(1, *shape)).numel())


class MCCNN(nn.Module):
    """The two-channel network. Inputs are raw front-end outputs; normalisation statistics of
    the training set live in buffers so a checkpoint carries them."""

    face_stats: Tensor
    mel_stats: Tensor

    def __init__(self, config: MCCNNConfig | None = None, fer: FER2013Net | None = None) -> None:
        """Build the network.

        Args:
            config: the architecture.
            fer: with ``config.vision == "fer2013"``, the FER2013 network to build on (default:
                :func:`affect.perception.fer2013.load_fer2013`, the pinned weights file).

        Raises:
            InvalidInput: ``vision="fer2013"`` and the weights file is missing or not the one.
        """
        super().__init__()
        c = self.config = config or MCCNNConfig()
        self.fer: FER2013Net | None = None
        if c.vision == "fer2013":
            if fer is None:
                from affect.perception.fer2013 import load_fer2013

                fer = load_fer2013()
            self.fer = fer.eval()
            self.vision: nn.Module = nn.Identity()
            nv = self.fer.feature_dim if c.fer_output == "features" else 7
        else:
            v1, v2 = c.vision_filters
            self.vision = nn.Sequential(
                nn.Conv2d(3, v1, c.vision_kernels[0]),
                nn.ReLU(),
                ShuntingConv2d(v1, v2, c.vision_kernels[1], c.shunting_decay, c.learnable_decay),
                nn.MaxPool2d(2),
                nn.Flatten(),
            )
            nv = _flat_size(self.vision, (3, c.face_size, c.face_size))
        a1, a2 = c.audio_filters
        self.audio = nn.Sequential(
            nn.Conv2d(1, a1, c.audio_kernels[0]),
            nn.ReLU(),
            nn.Conv2d(a1, a2, c.audio_kernels[1]),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Flatten(),
        )
        na = _flat_size(self.audio, (1, c.n_mels, c.mel_frames))
        self.drop = nn.Dropout(c.dropout)
        self.vision_dense = nn.Linear(nv, c.channel_dense)
        self.audio_dense = nn.Linear(na, c.channel_dense)
        self.fusion = nn.Linear(2 * c.channel_dense, c.feature_dim)
        self.head = nn.Linear(c.feature_dim, c.n_classes)
        self.vision_head = nn.Linear(c.channel_dense, c.n_classes)
        self.audio_head = nn.Linear(c.channel_dense, c.n_classes)
        self.register_buffer("face_stats", torch.tensor([0.0, 1.0]))
        self.register_buffer("mel_stats", torch.tensor([0.0, 1.0]))

    def train(self, mode: bool = True) -> MCCNN:
        """Training mode for everything but the FER2013 network's batch normalisation, which
        keeps the statistics of its 35,887 real faces (a few synthetic actors would skew them)."""
        super().train(mode)
        if self.fer is not None:
            self.fer.eval()
        return self

    def vision_parameters(self) -> list[nn.Parameter]:
        """The vision convolutions' parameters (the FER2013 network's, for ``fer2013``)."""
        return [*(self.fer if self.fer is not None else self.vision).parameters()]

    def set_input_stats(self, faces: Tensor, mels: Tensor) -> None:
        """Store the mean and standard deviation of the training inputs."""
        self.face_stats.copy_(torch.stack([faces.mean(), faces.std().clamp_min(1e-6)]))
        self.mel_stats.copy_(torch.stack([mels.mean(), mels.std().clamp_min(1e-6)]))

    def vision_trunk(self, faces: Tensor) -> Tensor:
        """Flattened output of the vision convolutions for faces (N x 3 x 64 x 64 in [0, 1]);
        with ``fer2013``, that network's features or logits."""
        if self.fer is not None:
            x = fer_input(faces)
            return self.fer.features(x) if self.config.fer_output == "features" else self.fer(x)
        return self.vision((faces - self.face_stats[0]) / self.face_stats[1])

    def audio_trunk(self, mels: Tensor) -> Tensor:
        """Flattened output of the audio convolutions for log-mels (N x 64 x 65)."""
        return self.audio(((mels - self.mel_stats[0]) / self.mel_stats[1]).unsqueeze(1))

    def vision_code(self, faces: Tensor) -> Tensor:
        """The 400-d vision representation of faces."""
        return F.relu(self.vision_dense(self.drop(self.vision_trunk(faces))))

    def audio_code(self, mels: Tensor) -> Tensor:
        """The 400-d audio representation of log-mels."""
        return F.relu(self.audio_dense(self.drop(self.audio_trunk(mels))))

    def from_trunks(self, vision: Tensor, audio: Tensor) -> tuple[Tensor, Tensor]:
        """(features, fused logits) from the two trunks' outputs."""
        v = F.relu(self.vision_dense(self.drop(vision)))
        a = F.relu(self.audio_dense(self.drop(audio)))
        feats = F.relu(self.fusion(self.drop(torch.cat([v, a], dim=1))))
        return feats, self.head(self.drop(feats))

    def features(self, faces: Tensor, mels: Tensor) -> Tensor:
        """The fused 300-d features."""
        return self.forward(faces, mels)[0]

    def forward(self, faces: Tensor, mels: Tensor) -> tuple[Tensor, Tensor]:
        """(300-d features, fused emotion logits)."""
        return self.from_trunks(self.vision_trunk(faces), self.audio_trunk(mels))

    def vision_logits(self, faces: Tensor) -> Tensor:
        """Logits of the vision channel alone (its pre-training head)."""
        return self.vision_logits_from_trunk(self.vision_trunk(faces))

    def vision_logits_from_trunk(self, vision: Tensor) -> Tensor:
        """Logits of the vision channel alone from its trunk's output."""
        return self.vision_head(self.drop(F.relu(self.vision_dense(self.drop(vision)))))

    def audio_logits(self, mels: Tensor) -> Tensor:
        """Logits of the audio channel alone (its pre-training head)."""
        return self.audio_head(self.drop(self.audio_code(mels)))

    @torch.no_grad()
    def encode(self, faces: Tensor, mels: Tensor, batch: int = 64) -> tuple[Tensor, Tensor]:
        """Features (N x 300) and emotion probabilities (N x 5), in eval mode, batched."""
        was = self.training
        self.eval()
        feats, probs = [], []
        for i in range(0, len(faces), batch):
            f, logits = self(faces[i : i + batch], mels[i : i + batch])
            feats.append(f)
            probs.append(logits.softmax(dim=1))
        self.train(was)
        if not feats:
            return torch.zeros(0, self.config.feature_dim), torch.zeros(0, self.config.n_classes)
        return torch.cat(feats), torch.cat(probs)
