"""What a replay is: :class:`ReplayConfig`, one frozen, validated, serialisable description.

A replay's every setting lives here, once: the participants and where their clips come from,
the stories, the condition, who rates, the online learner, the annotators and the models
(:class:`~nicosim.cache.models.ModelsConfig`). ``OUT/settings.json`` is its serialisation
(:func:`write_settings`, :func:`read_settings`), so ``nicosim replay --resume`` continues a
replay with exactly the settings it was started with. A study's run is a
:class:`ReplayConfig` plus a seed (:mod:`nicosim.study.config`).

:data:`OPTIONS` ties each setting to its ``nicosim replay`` option: the command maps the
options it was given onto fields through it (:meth:`ReplayConfig.from_options`), and the
messages, the summary's "What was run" table and ``summary.json``'s ``settings`` name the
settings by option. A new setting is one field and one :class:`Option` line.

Validation happens in one place, :meth:`ReplayConfig.__post_init__`: a config that exists can
run. Its messages name the options, as a person at the command line wrote them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal, get_args

from affect.io import SaveFileError, read_json, write_json
from nicosim.cache.models import VISION_CHANNELS, ModelsConfig
from nicosim.errors import InvalidInput
from nicosim.eyes.config import SENSINGS, SensingConfig, parse_resolution
from nicosim.replay.conditions import CONDITIONS, Condition, check_condition
from nicosim.replay.log import SETTINGS_JSON

__all__ = [
    "DATASETS",
    "OPTIONS",
    "REWARDS",
    "Learner",
    "Option",
    "ReplayConfig",
    "Reward",
    "is_manifest",
    "read_settings",
    "write_settings",
]

Reward = Literal["scripted", "human", "web"]
REWARDS: Final[tuple[Reward, ...]] = get_args(Reward)
DatasetName = Literal["ravdess", "savee", "manifest"]
DATASETS: Final[tuple[DatasetName, ...]] = get_args(DatasetName)
MAX_ANNOTATORS: Final = 1000
MAX_PARTICIPANTS: Final = 99


@dataclass(frozen=True)
class Learner:
    """How the agent learns online from the participant's ratings."""

    updates_per_dialogue: int = 50
    """Gradient updates after each rated training dialogue."""
    batch_size: int = 32
    """Minibatch size (drawn with replacement from the participant's buffer)."""
    buffer_size: int = 1000
    """Capacity of the participant's online buffer."""
    rehearsal: bool = True
    """Replay the pre-training's experience beside the ratings
    (:mod:`affect.expression.rehearsal`), so the critic does not forget what pre-training
    taught it (False: the ratings alone, the learner before rehearsal)."""
    rated_fraction: float = 0.5
    """Share of each minibatch drawn from the participant's ratings (the rest from the
    rehearsal; ignored without one)."""


@dataclass(frozen=True)
class ReplayConfig:
    """Everything that determines a replay's results (and where its models are cached).

    The models' ``seed`` is the model seed (``--model-seed``; the command gives it ``seed``
    when it is not given); their ``dataset``, ``data`` and ``held_out`` follow from
    :attr:`data`, :attr:`dataset` and the participants, so they are left at their defaults
    here (:func:`nicosim.replay.plan.plan_replay` fills them in).
    """

    participants: int = 6
    """Participants (the data set's last actors with :attr:`data`, else synthetic actors)."""
    seed: int = 0
    """Seeds the participants' expressivity, the annotators and the memories."""
    condition: Condition = "full"
    """What NICO runs with (:mod:`nicosim.replay.conditions`)."""
    reward: Reward = "scripted"
    """Who rates: ``scripted`` (the participant's appropriateness oracle), ``human`` (a person
    at the terminal) or ``web`` (a person in the browser: one participant)."""
    live: bool = False
    """The person tells each dialogue to their camera on the page (``reward`` web, one
    participant, no story video)."""
    data: str | None = None
    """A data set folder, or a manifest file: its last actors are the participants, the
    others train the perception (None: synthetic actors)."""
    dataset: DatasetName = "ravdess"
    """The layout of :attr:`data` (``manifest``: :attr:`data` is a CSV file listing the clips,
    :mod:`affect.data.manifest`)."""
    training_story: str | None = None
    """Story file (TOML; None: the built-in 21-dialogue story)."""
    evaluation_story: str | None = None
    """Story file (TOML; None: the built-in 10-dialogue story)."""
    appropriateness: str | None = None
    """JSON table of the appropriateness oracle (None: the built-in table)."""
    annotators: int = 10
    """Simulated annotators (the paper: 10)."""
    learner: Learner = field(default_factory=Learner)
    """Online learning."""
    models: ModelsConfig = field(default_factory=ModelsConfig)
    """How the cached models are built."""
    video: bool = True
    """Write each participant's story video."""
    face_size: tuple[int, int] = (320, 240)
    """Size of the face images (width, height)."""
    sensing: SensingConfig = field(default_factory=SensingConfig)
    """Where the perception's pixels come from (the clip, or NICO's eye) and where the
    participant sits (:mod:`nicosim.eyes`)."""
    cache: str | None = None
    """The models cache (None: :func:`~nicosim.cache.models.default_cache`); it does not
    change the results, so a resume may give another."""

    def __post_init__(self) -> None:
        for name in ("data", "training_story", "evaluation_story", "appropriateness", "cache"):
            value = getattr(self, name)
            if value is not None:  # saved absolute: a resume from elsewhere finds the same
                object.__setattr__(self, name, str(Path(value).expanduser().resolve()))
        object.__setattr__(self, "face_size", tuple(self.face_size))
        _validate(self)

    @property
    def synthetic(self) -> bool:
        """The participants are synthetic actors (no :attr:`data`)."""
        return self.data is None

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (``settings.json``'s ``config``)."""
        return _plain(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, doc: object, where: str = "config") -> ReplayConfig:
        """The config of :meth:`to_json`'s document.

        Raises:
            InvalidInput: an unknown key or a bad value, naming it.
        """
        return _build(cls, doc, where)

    @classmethod
    def from_options(
        cls, given: Mapping[str, Any], saved: ReplayConfig | None = None, where: str = ""
    ) -> ReplayConfig:
        """The config of the options given (by :attr:`Option.name`) over ``saved`` (a resumed
        replay's, from ``where``) or the defaults.

        A new replay's model seed is ``seed`` unless ``model_seed`` is given; ``live`` implies
        the web reward, one participant and no video unless they are given; a ``data`` file
        named ``*.csv`` is a manifest unless ``dataset`` is given.

        Raises:
            InvalidInput: a given option contradicts the saved one, or a bad value.
        """
        given = {k: v for k, v in given.items() if v is not None}
        if saved is not None:
            _check_contradictions(given, saved, where)
            base = saved
        else:
            base = cls()
            if given.get("live"):
                given = {"reward": "web", "participants": 1, "no_video": True} | given
            if "model_seed" not in given and "seed" in given:
                given["model_seed"] = given["seed"]
            if is_manifest(given.get("data")) and "dataset" not in given:
                given["dataset"] = "manifest"
        return _replace(base, {OPTION[k].field: OPTION[k].to_field(v) for k, v in given.items()})

    def described(self) -> list[tuple[str, str, Any]]:
        """Every setting as (option, field, value as the option): the summary's "What was run"
        table, built from the settings' names and values, never from their help."""
        return [(o.option, o.field, o.value(self)) for o in OPTIONS]


@dataclass(frozen=True)
class Option:
    """A setting's ``nicosim replay`` option and its field of :class:`ReplayConfig`."""

    option: str
    """The option, e.g. ``--updates-per-dialogue``."""
    field: str
    """The field, dotted into nested configs, e.g. ``learner.updates_per_dialogue``."""
    help: str
    """The option's help (the command's alone: the summary names a setting by its option)."""
    type: Callable[[str], Any] | None = int
    """How the command parses it (None: a flag)."""
    choices: tuple[str, ...] | None = None
    negated: bool = False
    """A flag that turns the field off (``--no-video``: ``video`` False)."""
    least: int | None = None
    """The smallest value a replay runs with."""
    most: int | None = None
    """The largest value a replay runs with (None: no bound here)."""
    overridable: bool = False
    """Another value on resume is no contradiction (it does not change the results)."""

    @property
    def name(self) -> str:
        """The option's argparse dest (``updates_per_dialogue``)."""
        return self.option.lstrip("-").replace("-", "_")

    def to_field(self, value: Any) -> Any:
        """The option's value as the field's."""
        if isinstance(value, Path):
            return str(value.expanduser().resolve())
        return (not value) if self.negated else value

    def value(self, config: ReplayConfig) -> Any:
        """The field's value as the option's (a flag: whether it is given)."""
        got = _get(config, self.field)
        return (not got) if self.negated else got


_M, _L, _S = ModelsConfig(), Learner(), SensingConfig()
OPTIONS: Final[tuple[Option, ...]] = (
    Option("--participants", "participants", "participants (default 6)", least=1),
    Option("--seed", "seed", "seeds everything (default 0)", least=0),
    Option(
        "--model-seed",
        "models.seed",
        "seeds the models and the recordings (default: --seed); a study's runs share one",
        least=0,
    ),
    Option(
        "--condition",
        "condition",
        "what NICO runs with: full (the paper's model, default) or one that takes a "
        f"mechanism away: {', '.join(CONDITIONS[1:])} (see nicosim.replay.conditions)",
        str,
        CONDITIONS,
    ),
    Option(
        "--reward",
        "reward",
        "who rates the faces: the participant's script, you at the "
        "terminal, or you in the browser (web: one participant; the page's link is printed) "
        "(default scripted)",
        str,
        REWARDS,
    ),
    Option(
        "--data",
        "data",
        "a data set folder, or a CSV manifest of your own clips (docs/perception.md): its "
        "last actors are the participants, the others train the perception (default: "
        "synthetic actors)",
        Path,
    ),
    Option(
        "--dataset",
        "dataset",
        "layout of --data: ravdess or savee file names, or a manifest (default: manifest for "
        "a .csv file, else ravdess)",
        str,
        DATASETS,
    ),
    Option(
        "--training-story", "training_story", "story file (TOML; default: the built-in one)", Path
    ),
    Option(
        "--evaluation-story",
        "evaluation_story",
        "story file (TOML; default: the built-in one)",
        Path,
    ),
    Option(
        "--appropriateness",
        "appropriateness",
        "JSON table of the oracle (default: the built-in table)",
        Path,
    ),
    Option(
        "--cache",
        "cache",
        "models cache (default: $NICOSIM_CACHE, else ~/.cache/nicosim)",
        Path,
        overridable=True,
    ),
    Option("--no-video", "video", "skip the story videos", None, negated=True),
    Option(
        "--live",
        "live",
        "you tell each dialogue to your camera and microphone on the page, "
        "and NICO perceives your recordings (implies --reward web and one participant; no "
        "story video)",
        None,
    ),
    Option(
        "--updates-per-dialogue",
        "learner.updates_per_dialogue",
        f"DDPG updates after each rated dialogue (default {_L.updates_per_dialogue})",
        least=0,
    ),
    Option(
        "--batch-size",
        "learner.batch_size",
        f"DDPG batch size of the online updates (default {_L.batch_size})",
        least=1,
    ),
    Option(
        "--no-rehearsal",
        "learner.rehearsal",
        "learn from the ratings alone, without replaying the pre-training's experience "
        "beside them (which keeps the critic from forgetting what it learnt)",
        None,
        negated=True,
    ),
    Option(
        "--rated-fraction",
        "learner.rated_fraction",
        "share of each online minibatch drawn from the participant's ratings "
        f"(default {_L.rated_fraction})",
        float,
        least=0,
        most=1,
    ),
    Option("--annotators", "annotators", "simulated annotators (default 10)", least=1),
    Option(
        "--actors",
        "models.actors",
        f"synthetic actors the perception trains on (default {_M.actors})",
    ),
    Option(
        "--statements",
        "models.statements",
        f"statements per synthetic actor, 1 or 2 (default {_M.statements})",
    ),
    Option(
        "--difficulty",
        "models.difficulty",
        f"synthetic difficulty, >= 0 (default {_M.difficulty:g})",
        float,
    ),
    Option(
        "--vision",
        "models.vision",
        "the perception's vision channel: paper (the paper's "
        "small CNN, trained on the synthetic actors) or fer2013 (the FER2013 network of real "
        f"faces, frozen) (default {_M.vision})",
        str,
        VISION_CHANNELS,
    ),
    *(
        Option(
            f"--epochs-{s}",
            f"models.epochs_{s}",
            f"perception epochs of the {s} stage (default: nicosim train perception's)",
            least=1,
        )
        for s in ("vision", "audio", "joint")
    ),
    Option(
        "--gwr-epochs",
        "models.gwr_epochs",
        f"Perception GWR epochs (default {_M.gwr_epochs})",
        least=1,
    ),
    Option(
        "--expression-episodes",
        "models.expression_episodes",
        f"DDPG pre-training episodes of the face (default {_M.expression_episodes})",
        least=1,
    ),
    Option(
        "--sensing",
        "sensing.sensing",
        "what the perception sees: direct (the clip's own frames, default) or eyes (the "
        "participant seated in the scene, seen through NICO's left eye camera while the neck "
        "keeps their face in view; the sound still comes from the clip)",
        str,
        SENSINGS,
    ),
    Option(
        "--participant-distance",
        "sensing.distance_m",
        f"metres from NICO's left eye to the participant's face (default {_S.distance_m:g}; "
        "with --sensing eyes)",
        float,
    ),
    Option(
        "--participant-offset",
        "sensing.offset_m",
        "metres the participant sits to the side, positive to the robot's left (default 0)",
        float,
    ),
    Option(
        "--participant-height",
        "sensing.height_m",
        "metres the participant's face is above NICO's eyes (default 0)",
        float,
    ),
    Option(
        "--participant-sway",
        "sensing.sway_m",
        "metres the participant moves about their seat while they speak (default 0: still)",
        float,
    ),
    Option(
        "--eye-resolution",
        "sensing.resolution",
        f"the eye camera's image, WIDTHxHEIGHT (default {'x'.join(map(str, _S.resolution))}, "
        "NICO's 2 MP cameras)",
        parse_resolution,
    ),
)
"""Every setting's option, in the order of the command's help."""
OPTION: Final[dict[str, Option]] = {o.name: o for o in OPTIONS}


def is_manifest(data: object) -> bool:
    """Whether a ``--data`` value names a manifest (a ``.csv`` file) rather than a folder."""
    return data is not None and Path(str(data)).suffix.lower() == ".csv"


def _get(config: Any, path: str) -> Any:
    for part in path.split("."):
        config = getattr(config, part)
    return config


def _replace(config: Any, changes: Mapping[str, Any]) -> Any:
    """``config`` with the dotted fields of ``changes`` replaced (nested configs rebuilt)."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for path, value in changes.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            top[head] = value
    for head, sub in nested.items():
        top[head] = _replace(top.get(head, getattr(config, head)), sub)
    return dataclasses.replace(config, **top)


def _shown(value: Any) -> str:
    if value is None:
        return "(not given)"
    if isinstance(value, bool):
        return "(given)" if value else "(not given)"
    return str(value)


def _check_contradictions(given: Mapping[str, Any], saved: ReplayConfig, where: str) -> None:
    for name, value in given.items():
        o = OPTION[name]
        was = o.value(saved)
        if o.overridable or was == (o.to_field(value) if not o.negated else value):
            continue
        raise InvalidInput(
            f"{o.option} {_shown(o.to_field(value) if not o.negated else value)} contradicts "
            f"the replay in {where}, saved with {o.option} {_shown(was)}: leave {o.option} out "
            "to continue it as it was started, or give another --out folder for new settings"
        )


def _check_type(o: Option, value: Any) -> None:
    """Refuse a number of the wrong kind (a study file's ``epochs_audio = 1.5``, ``"x"``)."""
    if value is None or o.type not in (int, float):
        return
    kinds: tuple[type, ...] = (int,) if o.type is int else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds):
        want = "a whole number" if o.type is int else "a number"
        raise InvalidInput(f"{o.option}: expected {want}, got {value!r}")


def _validate(c: ReplayConfig) -> None:
    """Refuse values no replay can run with (the messages name the options)."""
    try:
        check_condition(c.condition, "--condition")
    except ValueError as exc:
        raise InvalidInput(str(exc)) from None
    if c.reward not in REWARDS:
        raise InvalidInput(f"--reward {c.reward!r}: expected one of {', '.join(REWARDS)}")
    if c.dataset not in DATASETS:
        raise InvalidInput(f"--dataset {c.dataset!r}: expected one of {', '.join(DATASETS)}")
    if c.live:  # one person rating in the browser
        for option, value, want in (
            ("--reward", c.reward, "web"),
            ("--participants", c.participants, 1),
        ):
            if value != want:
                raise InvalidInput(
                    f"--live: one person tells the stories in the browser; leave {option} out "
                    f"(it is {want} with --live), not {option} {value}"
                )
        if c.video:
            raise InvalidInput("--live: no story video (the recordings are not constant-rate)")
        if c.sensing.eyes:
            raise InvalidInput(
                "--live: a live participant is perceived from their own camera as they upload; "
                "--sensing eyes replays recorded clips in the scene"
            )
    for o in OPTIONS:
        value = _get(c, o.field)
        _check_type(o, value)
        if o.least is not None and value is not None and value < o.least:
            raise InvalidInput(f"{o.option} must be >= {o.least}, got {value}")
        if o.most is not None and value is not None and value > o.most:
            raise InvalidInput(f"{o.option} must be <= {o.most}, got {value}")
    m = c.models
    from nicosim.training.perception import check_synthetic

    check_synthetic(m.actors, m.statements, m.difficulty)
    for option, value, most in (
        ("--annotators", c.annotators, MAX_ANNOTATORS),
        ("--participants", c.participants, MAX_PARTICIPANTS),
    ):
        if value > most:
            raise InvalidInput(f"{option} must be at most {most}, got {value}")
    if c.reward == "web" and c.participants != 1:
        raise InvalidInput(
            "--reward web: one participant rates in the browser; use --participants 1, "
            f"not {c.participants}"
        )
    if (m.dataset, m.data, m.held_out) != ("synthetic", None, ()):
        raise InvalidInput(
            "models.dataset, models.data and models.held_out follow from data, dataset and "
            "the participants: leave them at their defaults"
        )


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _build(cls: type, doc: Any, where: str) -> Any:
    """A (nested) frozen config from plain JSON, tuples from lists; unknown keys refused."""
    if not isinstance(doc, Mapping):
        raise InvalidInput(f"{where}: expected an object")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(doc) - set(fields))
    if unknown:
        raise InvalidInput(f"{where}.{unknown[0]}: unknown key; expected one of {sorted(fields)}")
    nested = {"learner": Learner, "models": ModelsConfig, "sensing": SensingConfig}
    kwargs = {}
    for k, v in doc.items():
        if k in nested and cls is ReplayConfig:
            v = _build(nested[k], v, f"{where}.{k}")
        elif isinstance(v, list):
            v = tuple(v)
        kwargs[k] = v
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{where}: {exc}") from None


SETTINGS_FORMAT: Final = "nicosim.replay.settings"
SETTINGS_VERSION: Final = 2
"""2: the whole :class:`ReplayConfig` (1, before it: the command's options)."""


def write_settings(out: Path, config: ReplayConfig) -> None:
    """Save ``config`` as ``out/settings.json`` (atomically)."""
    doc = {"format": SETTINGS_FORMAT, "version": SETTINGS_VERSION, "config": config.to_json()}
    write_json(out / SETTINGS_JSON, doc)


def read_settings(out: Path) -> ReplayConfig | None:
    """The config saved with the replay in ``out`` (None when there is none).

    Raises:
        SaveFileError: the settings file is unreadable, not one, or of an older version (the
            message says how to go on).
    """
    path = out / SETTINGS_JSON
    if not path.is_file():
        return None
    doc = read_json(path)
    if not (isinstance(doc, dict) and doc.get("format") == SETTINGS_FORMAT):
        raise SaveFileError(f"{path}: not a nicosim replay settings file")
    if doc.get("version") != SETTINGS_VERSION:
        raise SaveFileError(
            f"{path}: settings version {doc.get('version')} of an earlier nicosim, this one "
            f"reads {SETTINGS_VERSION}: start the replay again (--overwrite) or use another --out"
        )
    try:
        return ReplayConfig.from_json(doc.get("config"), f"{path}: config")
    except InvalidInput as exc:
        raise SaveFileError(str(exc)) from None
