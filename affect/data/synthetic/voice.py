"""Speech-like voiced audio for the synthetic actors, its prosody carrying the emotion.

A source-filter toy: a glottal harmonic series at the pitch contour, shaped by a spectral
tilt and the formants of a vowel sequence, gated into syllables with noise bursts for the
consonants between them. The emotion sets pitch level and range, loudness, speaking rate,
the contour of each syllable and the voice quality (tense/bright for anger, breathy for
sadness), scaled by intensity, as in the acted speech of RAVDESS and SAVEE.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["PROSODY", "Prosody", "Speech", "VoiceIdentity", "random_voice", "synthesize"]

VOWELS = np.array(
    [
        (730, 1090, 2440),
        (530, 1840, 2480),
        (270, 2290, 3010),
        (570, 840, 2410),
        (300, 870, 2240),
        (660, 1720, 2410),
    ],
    np.float32,
)
"""F1-F3 (Hz) of a few vowels of an adult male voice."""


@dataclass(frozen=True)
class VoiceIdentity:
    """One actor's voice."""

    f0: float
    """Speaking pitch (Hz) when neutral."""
    tract: float
    """Vocal-tract scale of the formants (about 1 male, 1.17 female)."""
    tilt_db: float
    """Spectral tilt in dB per octave when neutral (negative)."""
    rate: float
    """Neutral speaking rate, syllables per second."""
    loudness: float
    """Neutral RMS level."""


@dataclass(frozen=True)
class Prosody:
    """Change of the voice with an emotion at intensity 1."""

    pitch: float
    """Pitch level change in semitones."""
    range_st: float
    """Pitch movement within syllables (semitones)."""
    slope: float
    """Syllable contour: + rising, - falling (fraction of the range)."""
    gain_db: float
    """Loudness change."""
    rate: float
    """Speaking rate factor."""
    tilt_db: float
    """Spectral tilt change (+ brighter, tense voice)."""
    breath: float
    """Aspiration noise level (breathy voice)."""


PROSODY: dict[str, Prosody] = {
    "anger": Prosody(
        pitch=4.0, range_st=4.0, slope=-0.8, gain_db=9.0, rate=1.2, tilt_db=5.0, breath=0.0
    ),
    "happiness": Prosody(
        pitch=5.0, range_st=7.0, slope=0.6, gain_db=5.0, rate=1.3, tilt_db=3.0, breath=0.02
    ),
    "sadness": Prosody(
        pitch=-2.0, range_st=1.0, slope=-0.3, gain_db=-8.0, rate=0.7, tilt_db=-4.0, breath=0.15
    ),
    "surprise": Prosody(
        pitch=9.0, range_st=11.0, slope=1.0, gain_db=4.0, rate=1.0, tilt_db=1.0, breath=0.05
    ),
    "neutral": Prosody(
        pitch=0.0, range_st=2.0, slope=-0.2, gain_db=0.0, rate=1.0, tilt_db=0.0, breath=0.02
    ),
}


@dataclass(frozen=True)
class Speech:
    """Synthesised audio and its articulation envelope."""

    audio: npt.NDArray[np.float32]
    """Mono samples in [-1, 1]."""
    envelope: npt.NDArray[np.float32]
    """Jaw opening per sample in [0, 1] (drives the face's mouth)."""


def random_voice(rng: np.random.Generator, spread: float = 1.0) -> VoiceIdentity:
    """A random male or female voice; ``spread`` scales how far voices differ."""
    female = bool(rng.integers(2))
    f0 = (205.0 if female else 115.0) * 2 ** (spread * rng.uniform(-3, 3) / 12)
    return VoiceIdentity(
        f0=float(f0),
        tract=float((1.17 if female else 1.0) * (1 + 0.05 * spread * rng.uniform(-1, 1))),
        tilt_db=float(-12 + 2 * spread * rng.uniform(-1, 1)),
        rate=float(4.0 * (1 + 0.12 * spread * rng.uniform(-1, 1))),
        loudness=float(0.08 * 10 ** (spread * rng.uniform(-2, 2) / 20)),
    )


def synthesize(
    voice: VoiceIdentity,
    prosody: Prosody,
    intensity: float,
    duration: float,
    rng: np.random.Generator,
    sample_rate: int = 16000,
    onset: float = 0.15,
    vowels: npt.NDArray[np.int64] | None = None,
) -> Speech:
    """Speak a run of syllables for ``duration`` seconds (starting after ``onset`` s).

    Args:
        voice: the speaker.
        prosody: the emotion's change of voice, applied at ``intensity`` (0 = neutral voice).
        intensity: emotion strength, usually 0..1.
        duration: clip length in seconds.
        rng: randomness (jitter of timing and pitch, noise).
        sample_rate: output rate.
        onset: silence before speech starts.
        vowels: the vowel index sequence of the sentence (random when None).
    """
    n = round(duration * sample_rate)
    k = float(intensity)
    rate = voice.rate * (1 + k * (prosody.rate - 1))
    f0_base = voice.f0 * 2 ** (k * prosody.pitch / 12)
    env = np.zeros(n, np.float32)
    st = np.zeros(n, np.float32)  # pitch movement in semitones
    formants = np.zeros((n, 3), np.float32)
    burst = np.zeros(n, np.float32)
    start, i = onset, 0
    end_speech = duration - 0.1
    while start < end_speech:
        dur = rng.uniform(0.75, 1.25) / rate
        a, b = int(start * sample_rate), min(n, int((start + dur) * sample_rate))
        if b - a < 8:
            break
        x = np.linspace(0.0, 1.0, b - a, dtype=np.float32)
        env[a:b] = np.abs(np.sin(np.pi * x)) ** 0.7 * rng.uniform(0.7, 1.0)
        rng_st = (prosody.range_st * k + 1.0) * rng.uniform(0.7, 1.3)
        slope = prosody.slope * k + (1 - k) * -0.2
        st[a:b] = rng_st * (slope * (x - 0.5) + 0.35 * np.sin(np.pi * x))
        v = vowels[i % len(vowels)] if vowels is not None else rng.integers(len(VOWELS))
        formants[a:b] = VOWELS[v] * voice.tract
        c = min(n, a + int(0.04 * sample_rate))
        burst[a:c] = 1.0  # consonant onset
        start += dur + rng.uniform(0.02, 0.08)
        i += 1
    jitter = np.cumsum(rng.normal(0, 0.02, n)).astype(np.float32) / np.sqrt(sample_rate)
    f0 = f0_base * 2 ** ((st + jitter) / 12)
    phase = 2 * np.pi * np.cumsum(f0) / sample_rate
    tilt = voice.tilt_db + k * prosody.tilt_db
    n_harm = int(min(60, (sample_rate / 2 - 200) / f0.min()))
    voiced = np.zeros(n, np.float32)
    # Harmonic amplitudes change slowly: evaluate them every 2 ms and interpolate.
    ctrl = np.arange(0, n, 32)
    t_all = np.arange(n, dtype=np.float32)
    phase32 = np.mod(phase, 2 * np.pi).astype(np.float32)  # small angles keep float32 exact
    f0_c, form_c = f0[ctrl, None], formants[ctrl]
    width_c = 80 + 0.06 * form_c
    weights = np.array([1.0, 0.6, 0.3], np.float32)
    for h in range(1, n_harm + 1):
        fh = h * f0_c
        gain_c = (h ** (tilt / 6.02)) * np.sum(
            np.exp(-0.5 * ((fh - form_c) / width_c) ** 2) * weights, axis=1
        ) + 0.01
        gain_c *= fh[:, 0] < sample_rate / 2 - 100
        gain = np.interp(t_all, ctrl.astype(np.float32), gain_c).astype(np.float32)
        voiced += gain * np.sin(h * phase32)
    voiced /= np.sqrt(np.mean(voiced[env > 0.3] ** 2) + 1e-12) if np.any(env > 0.3) else 1.0
    noise = rng.standard_normal(n).astype(np.float32)
    hiss = np.diff(noise, prepend=0.0).astype(np.float32) * 0.5  # consonant/breath: bright
    breath = prosody.breath * k + 0.02 * (1 - k)
    signal = env * (voiced + breath * 6 * hiss) + burst * 0.5 * hiss * (env > 0)
    level = voice.loudness * 10 ** (k * prosody.gain_db / 20)
    out = np.clip(level * signal, -1.0, 1.0).astype(np.float32)
    return Speech(out, np.clip(env, 0, 1).astype(np.float32))
