"""Synthetic actors: real RAVDESS-layout mp4 files, seeded, differing in identity and emotion."""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
import pytest

from affect.data import read_dataset
from affect.data.synthetic import SyntheticConfig, generate, render_clip
from affect.emotions import EMOTIONS
from affect.media import probe, read_audio

TINY = SyntheticConfig(n_actors=1, duration_s=1.0, seed=5)


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synthetic")
    generate(root, TINY, progress=False)
    return root


def test_files_follow_ravdess_and_are_h264_with_aac(tiny_set: Path) -> None:
    index = read_dataset("synthetic", tiny_set)
    assert len(index.items) == 18 and not index.skipped  # 4 emotions x 2 intensities x 2 + 2
    assert sorted({i.emotion.label for i in index.items}) == sorted(EMOTIONS)
    clip = index.items[0].video
    assert clip.parent.name == "Actor_01"
    with av.open(str(clip)) as c:
        assert c.streams.video[0].codec_context.name == "h264"
        assert c.streams.audio[0].codec_context.name == "aac"
        assert c.streams.audio[0].codec_context.sample_rate == 48000
    info = probe(clip)
    assert info.fps == 25.0 and (info.width, info.height) == (320, 240) and info.has_audio
    assert abs(len(read_audio(clip)) - 16000) < 1000


def test_same_seed_same_files(tiny_set: Path, tmp_path: Path) -> None:
    cfg = SyntheticConfig(n_actors=1, duration_s=1.0, seed=5)
    again = generate(tmp_path, cfg, progress=False, workers=1)
    for path in again[:3]:
        assert path.read_bytes() == (tiny_set / path.relative_to(tmp_path)).read_bytes()


def test_a_folder_of_another_config_is_refused(tiny_set: Path) -> None:
    with pytest.raises(ValueError, match="another config"):
        generate(tiny_set, SyntheticConfig(n_actors=2, duration_s=1.0, seed=5), progress=False)


def test_a_folder_of_an_older_drawing_is_refused(tiny_set: Path, tmp_path: Path) -> None:
    """Clips of the faces drawn before (a manifest without ``drawing``) are never mixed with
    today's: a training on that folder would learn two populations."""
    import json
    import shutil

    from affect.data.synthetic import DRAWING

    old = tmp_path / "old"
    shutil.copytree(tiny_set, old)
    manifest = json.loads((old / "synthetic.json").read_text())
    assert manifest["drawing"] == DRAWING
    del manifest["drawing"]
    (old / "synthetic.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=rf"drawing 1 .*draws {DRAWING}; use an empty folder"):
        generate(old, SyntheticConfig(n_actors=1, duration_s=1.0, seed=5), progress=False)


def test_caches_are_named_by_the_drawing_and_the_cache_version(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A redrawing gives new cache folders for what is rendered from or trained on the actors
    (the participants' recordings, the perception), and leaves a real data set's as they were;
    a new cache version gives new folders for everything."""
    import nicosim.cache.models as models
    from affect.data.synthetic import DRAWING
    from nicosim.cache.models import ModelsConfig
    from nicosim.participants.recordings import synthetic_recordings

    synthetic = ModelsConfig()
    ravdess = ModelsConfig(dataset="ravdess", data="/data/RAVDESS")
    before = synthetic.key("seed"), ravdess.key("seed")
    folder = synthetic_recordings(tmp_path, synthetic).folder
    assert folder.name == f"participants-{synthetic.key('seed', 'difficulty')}"
    monkeypatch.setattr(models, "DRAWING", DRAWING + 1)
    assert synthetic.key("seed") != before[0] and ravdess.key("seed") == before[1]
    monkeypatch.setattr(models, "CACHE_VERSION", models.CACHE_VERSION + 1)
    assert ravdess.key("seed") != before[1]
    assert synthetic_recordings(tmp_path, synthetic).folder != folder


def test_actors_differ_and_expressions_move() -> None:
    cfg = SyntheticConfig(n_actors=2, duration_s=1.2, seed=1)
    a1, _ = render_clip(cfg, 1, "neutral", 1, 1, 1)
    a2, _ = render_clip(cfg, 2, "neutral", 1, 1, 1)
    face = (slice(50, 190), slice(90, 230))
    assert np.abs(a1[0][face].astype(float) - a2[0][face]).mean() > 10  # another face
    s, voice_s = render_clip(cfg, 1, "surprise", 2, 1, 1)
    n, _ = render_clip(cfg, 1, "neutral", 1, 1, 1)
    change_s = np.abs(s[-1].astype(float) - s[0]).mean()
    change_n = np.abs(n[-1].astype(float) - n[0]).mean()
    assert change_s > change_n  # the surprise face moves away from rest
    assert voice_s.dtype == np.float32 and len(voice_s) == 1.2 * 16000


def test_difficulty_zero_is_cleaner() -> None:
    easy = SyntheticConfig(n_actors=1, duration_s=0.6, difficulty=0.0)
    hard = SyntheticConfig(n_actors=1, duration_s=0.6, difficulty=1.5)
    fe, _ = render_clip(easy, 1, "neutral", 1, 1, 1)
    fh, _ = render_clip(hard, 1, "neutral", 1, 1, 1)

    # Pixel noise: the difference of consecutive frames of a still backdrop corner.
    def noise(frames: list[np.ndarray]) -> float:
        return float(
            np.std(frames[1][:20, :20].astype(float) - frames[0][:20, :20], axis=(0, 1)).min()
        )

    assert noise(fe) < noise(fh)
