"""What a replay is: :class:`ReplayConfig`, one frozen, validated, serialisable description.

A replay's every setting lives here, once: the participants and where their clips come from,
the stories, the condition, who rates, the online learner, the annotators and the models
(:class:`~nicosim.cache.models.ModelsConfig`). ``OUT/settings.json`` is its serialisation
(:func:`write_settings`, :func:`read_settings`), so ``nicosim replay --resume`` continues a
replay with exactly the settings it was started with. A study's run is a
:class:`ReplayConfig` plus a seed (:mod:`nicosim.study.config`).

:data:`OPTIONS` describes each setting once: its ``nicosim replay`` option, its help (the
default taken from the config, :meth:`Option.help_for`), its bounds, what it needs to act, and
whether a study's runs take it (:attr:`Option.study`: ``nicosim study`` generates those options
from this table, and a study file's ``[replay]`` table is :meth:`ReplayConfig.from_json`'s
document). The command maps the options it was given onto fields through it
(:meth:`ReplayConfig.from_options`, :meth:`ReplayConfig.with_options`); the summary's "What
was run" table and ``summary.json``'s ``settings`` name the settings by option. A new setting
is one field and one :class:`Option` line, and it reaches the replay, the study, the study
file, ``settings.json`` and ``--resume``.

Validation happens in one place, :meth:`ReplayConfig.__post_init__`: a config that exists can
run. Its errors (:class:`~nicosim.errors.InvalidSetting`) name the settings by field; the
command line shows each as its option (:func:`flag`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal, cast, get_args

from affect.io import SaveFileError, read_json, write_json
from nicosim.cache.models import VISION_CHANNELS, ModelsConfig
from nicosim.errors import InvalidInput, InvalidSetting
from nicosim.eyes.config import SENSINGS, SensingConfig, parse_resolution
from nicosim.replay.conditions import CONDITIONS, Condition, check_condition
from nicosim.replay.log import SETTINGS_JSON

__all__ = [
    "DATASETS",
    "FLAGS",
    "OPTIONS",
    "PATH_FIELDS",
    "REWARDS",
    "STUDY_OPTIONS",
    "Learner",
    "Needs",
    "Option",
    "ReplayConfig",
    "Reward",
    "check_needs",
    "flag",
    "is_manifest",
    "read_settings",
    "write_settings",
]

Reward = Literal["scripted", "human", "web"]
REWARDS: Final[tuple[Reward, ...]] = get_args(Reward)
DatasetName = Literal["ravdess", "savee", "manifest"]
DATASETS: Final[tuple[DatasetName, ...]] = get_args(DatasetName)
PATH_FIELDS: Final = ("data", "training_story", "evaluation_story", "appropriateness", "cache")
"""The settings that are paths (saved absolute: a resume from elsewhere finds the same files;
a study file's are relative to it)."""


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
        for name in PATH_FIELDS:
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
        given = _given(given)
        if saved is not None:
            _check_contradictions(given, saved, where)
            return saved.with_options(given)
        if given.get("live"):
            given = {"reward": "web", "participants": 1, "no_video": True} | given
        if "model_seed" not in given and "seed" in given:
            given["model_seed"] = given["seed"]
        if is_manifest(given.get("data")) and "dataset" not in given:
            given["dataset"] = "manifest"
        return cls().with_options(given)

    def with_options(self, given: Mapping[str, Any]) -> ReplayConfig:
        """This config with the options given (by :attr:`Option.name`; None: not given) in
        place of its values: a study's runs from its command's options, over its file's.

        Raises:
            InvalidSetting: an unknown option, a bad value, or an option that does nothing
                under the others (naming the settings).
        """
        given = _given(given)
        config = _replace(self, {OPTION[k].field: OPTION[k].to_field(v) for k, v in given.items()})
        check_needs(config, [OPTION[k] for k in given])
        return cast(ReplayConfig, config)

    def described(self) -> list[tuple[str, str, Any]]:
        """Every setting as (option, field, value as the option): the summary's "What was run"
        table, built from the settings' names and values, never from their help."""
        return [(o.option, o.field, o.value(self)) for o in OPTIONS]


@dataclass(frozen=True)
class Needs:
    """The setting an option acts through: without it the option does nothing, so giving it
    is refused by name instead of being recorded as if it were used."""

    field: str
    """The setting it needs, dotted (``sensing.sensing``)."""
    value: Any = None
    """The value that setting must have (None: any value but None, i.e. given)."""
    why: str = ""
    """The sentence that says so (``{field}`` templates), e.g. ``only with {sensing.sensing}
    eyes``."""

    def met(self, config: ReplayConfig) -> bool:
        """Whether ``config`` has the setting this needs."""
        got = _get(config, self.field)
        return got is not None if self.value is None else got == self.value


@dataclass(frozen=True)
class Option:
    """A setting's ``nicosim replay`` option and its field of :class:`ReplayConfig`.

    The field is described once: the option's help (with its default taken from the config a
    command starts from, :meth:`help_for`), its bounds (checked in the one loop of
    ``__post_init__``), whether a study's runs take it (:attr:`study`) and what it needs.
    """

    option: str
    """The option, e.g. ``--updates-per-dialogue``."""
    field: str
    """The field, dotted into nested configs, e.g. ``learner.updates_per_dialogue``."""
    help: str
    """The option's help; ``{default}`` stands for the default of the command's config."""
    type: Callable[[str], Any] | None = int
    """How the command parses it (None: a flag)."""
    choices: tuple[str, ...] | None = None
    negated: bool = False
    """A flag that turns the field off (``--no-video``: ``video`` False)."""
    least: float | None = None
    """The smallest value a replay runs with."""
    most: float | None = None
    """The largest value a replay runs with (None: no bound here)."""
    overridable: bool = False
    """Another value on resume is no contradiction (it does not change the results)."""
    study: bool = False
    """A study's runs take it too (``nicosim study``'s option and its file's ``[replay]``); the
    others are each run's own (the seed, the condition) or no study's (the reward, the data)."""
    needs: Needs | None = None
    """The setting without which it does nothing (None: it always acts)."""
    unset: str = "none"
    """What the default means when the field's default is None (its help's ``{default}``)."""
    metavar: str | None = None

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

    def help_for(self, base: ReplayConfig) -> str:
        """The help, its ``{default}`` the value of ``base`` (the command's starting config)."""
        value = _get(base, self.field)
        if value is None:
            shown = self.unset
        elif isinstance(value, tuple):
            shown = "x".join(map(str, value))
        elif isinstance(value, float):
            shown = f"{value:g}"
        else:
            shown = str(value)
        return self.help.replace("{default}", shown)


_SEED_MOST: Final = 2**32 - 1
"""numpy's and torch's seeds are 32-bit."""
_EYES = Needs("sensing.sensing", "eyes", "only with {sensing.sensing} eyes")
OPTIONS: Final[tuple[Option, ...]] = (
    Option(
        "--participants",
        "participants",
        "participants (default {default})",
        least=1,
        most=99,
        study=True,
    ),
    Option("--seed", "seed", "seeds everything (default {default})", least=0, most=_SEED_MOST),
    Option(
        "--model-seed",
        "models.seed",
        "seeds the models and the recordings, built once and cached (a replay's default: "
        "its --seed; a study's: {default}, for all its runs)",
        least=0,
        most=_SEED_MOST,
        study=True,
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
        "(default {default})",
        str,
        REWARDS,
    ),
    Option(
        "--data",
        "data",
        "a data set folder, or a CSV manifest of your own clips (docs/perception.md): its "
        "last actors are the participants, the others train the perception (default: "
        "{default})",
        Path,
        unset="synthetic actors",
    ),
    Option(
        "--dataset",
        "dataset",
        "layout of --data: ravdess or savee file names, or a manifest (default: manifest for "
        "a .csv file, else ravdess)",
        str,
        DATASETS,
        needs=Needs("data", None, "only with {data}, the layout of its folder"),
    ),
    Option(
        "--training-story",
        "training_story",
        "story file (TOML) every participant tells to train NICO (default: {default})",
        Path,
        study=True,
        unset="the built-in one",
        metavar="FILE",
    ),
    Option(
        "--evaluation-story",
        "evaluation_story",
        "story file (TOML) every participant tells to evaluate NICO (default: {default})",
        Path,
        study=True,
        unset="the built-in one",
        metavar="FILE",
    ),
    Option(
        "--appropriateness",
        "appropriateness",
        "JSON table of the oracle (default: {default})",
        Path,
        study=True,
        unset="the built-in table",
        metavar="FILE",
    ),
    Option(
        "--cache",
        "cache",
        "models cache (default: {default})",
        Path,
        overridable=True,
        study=True,
        unset="$NICOSIM_CACHE, else ~/.cache/nicosim",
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
        "DDPG updates after each rated dialogue (default {default})",
        least=0,
        most=100_000,
        study=True,
    ),
    Option(
        "--batch-size",
        "learner.batch_size",
        "DDPG batch size of the online updates (default {default})",
        least=1,
        most=100_000,
        study=True,
    ),
    Option(
        "--no-rehearsal",
        "learner.rehearsal",
        "learn from the ratings alone, without replaying the pre-training's experience "
        "beside them (which keeps the critic from forgetting what it learnt)",
        None,
        negated=True,
        study=True,
    ),
    Option(
        "--rated-fraction",
        "learner.rated_fraction",
        "share of each online minibatch drawn from the participant's ratings "
        "(default {default}; the rest from the rehearsal)",
        float,
        least=0,
        most=1,
        study=True,
        needs=Needs(
            "learner.rehearsal",
            True,
            "only beside the rehearsal, which {learner.rehearsal} turns off",
        ),
    ),
    Option(
        "--annotators",
        "annotators",
        "simulated annotators (default {default})",
        least=1,
        most=1000,
        study=True,
    ),
    Option(
        "--actors",
        "models.actors",
        "synthetic actors the perception trains on (default {default})",
        least=2,
        most=99,
        study=True,
    ),
    Option(
        "--statements",
        "models.statements",
        "statements per synthetic actor, 1 or 2 (default {default})",
        least=1,
        most=2,
        study=True,
    ),
    Option(
        "--difficulty",
        "models.difficulty",
        "synthetic difficulty, >= 0 (default {default})",
        float,
        least=0,
        most=100,
        study=True,
    ),
    Option(
        "--vision",
        "models.vision",
        "the perception's vision channel: paper (the paper's "
        "small CNN, trained on the synthetic actors) or fer2013 (the FER2013 network of real "
        "faces, frozen) (default {default})",
        str,
        VISION_CHANNELS,
        study=True,
    ),
    *(
        Option(
            f"--epochs-{s}",
            f"models.epochs_{s}",
            f"perception epochs of the {s} stage (default: {{default}})",
            least=1,
            most=100_000,
            study=True,
            unset="nicosim train perception's",
        )
        for s in ("vision", "audio", "joint")
    ),
    Option(
        "--gwr-epochs",
        "models.gwr_epochs",
        "Perception GWR epochs (default {default})",
        least=1,
        most=100_000,
        study=True,
    ),
    Option(
        "--expression-episodes",
        "models.expression_episodes",
        "DDPG pre-training episodes of the face (default {default})",
        least=1,
        most=10_000_000,
        study=True,
    ),
    Option(
        "--sensing",
        "sensing.sensing",
        "what the perception sees: direct (the clip's own frames) or eyes (the "
        "participant seated in the scene, seen through NICO's left eye camera while the neck "
        "keeps their face in view; the sound still comes from the clip) (default {default})",
        str,
        SENSINGS,
        study=True,
    ),
    Option(
        "--participant-distance",
        "sensing.distance_m",
        "metres from NICO's left eye to the participant's face (default {default}; "
        "with --sensing eyes)",
        float,
        study=True,
        needs=_EYES,
        metavar="M",
    ),
    Option(
        "--participant-offset",
        "sensing.offset_m",
        "metres the participant sits to the side, positive to the robot's left "
        "(default {default}; with --sensing eyes)",
        float,
        study=True,
        needs=_EYES,
        metavar="M",
    ),
    Option(
        "--participant-height",
        "sensing.height_m",
        "metres the participant's face is above NICO's eyes (default {default}; with "
        "--sensing eyes)",
        float,
        study=True,
        needs=_EYES,
        metavar="M",
    ),
    Option(
        "--participant-sway",
        "sensing.sway_m",
        "metres the participant moves about their seat while they speak (default {default}: "
        "still; with --sensing eyes)",
        float,
        study=True,
        needs=_EYES,
        metavar="M",
    ),
    Option(
        "--eye-resolution",
        "sensing.resolution",
        "the eye camera's image, WIDTHxHEIGHT (default {default}, NICO's 2 MP cameras; with "
        "--sensing eyes)",
        parse_resolution,
        study=True,
        needs=_EYES,
        metavar="WxH",
    ),
)
"""Every setting's option, in the order of the command's help."""
OPTION: Final[dict[str, Option]] = {o.name: o for o in OPTIONS}
STUDY_OPTIONS: Final[tuple[Option, ...]] = tuple(o for o in OPTIONS if o.study)
"""The settings a study's runs take (``nicosim study``'s options for them)."""
FLAGS: Final[dict[str, str]] = {o.field: o.option for o in OPTIONS}
"""Each field's option: what ``nicosim replay`` names it by (:func:`flag`)."""


def flag(field: str) -> str:
    """The option of ``field`` (an :class:`~nicosim.errors.InvalidSetting`'s name at the
    command line); a field without one is shown as itself."""
    return FLAGS.get(field, field)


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
        try:
            top[head] = _replace(top.get(head, getattr(config, head)), sub)
        except InvalidSetting as exc:  # the nested config names its own fields
            raise within(exc, head) from None
    return dataclasses.replace(config, **top)


def within(exc: InvalidSetting, head: str) -> InvalidSetting:
    """``exc`` of a nested config, its settings named from the config that holds it
    (``distance_m`` of ``sensing``: ``sensing.distance_m``)."""
    return InvalidSetting(
        InvalidSetting._FIELD.sub(lambda m: "{" + f"{head}.{m.group(1)}" + "}", exc.template)
    )


def _given(given: Mapping[str, Any]) -> dict[str, Any]:
    """The options given (None: not given), each a known one."""
    given = {k: v for k, v in given.items() if v is not None}
    unknown = sorted(set(given) - set(OPTION))
    if unknown:
        raise InvalidInput(f"{unknown[0]}: no such replay option")
    return given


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
        f = "{" + o.field + "}"
        raise InvalidSetting(
            f"{f} {_shown(o.to_field(value) if not o.negated else value)} contradicts "
            f"the replay in {where}, saved with {f} {_shown(was)}: leave {f} out "
            "to continue it as it was started, or give another --out folder for new settings"
        )


def check_needs(config: ReplayConfig, given: Iterable[Option] = ()) -> None:
    """Refuse a setting that does nothing under the others: one of ``given`` (an option
    given at all), or any whose value is not its default (a file's, a Python caller's).

    Raises:
        InvalidSetting: naming the setting and the one it needs.
    """
    given = list(given)
    for o in OPTIONS:
        if o.needs is None or o.needs.met(config):
            continue
        if o in given or _get(config, o.field) != _default(o.field):
            f = "{" + o.field + "}"
            raise InvalidSetting(
                f"{f} does nothing here: it acts {o.needs.why}; leave {f} out, or set "
                "{" + o.needs.field + "} as it needs"
            )


def _default(path: str) -> Any:
    """The default of a dotted field of :class:`ReplayConfig` (without building one)."""
    cls: Any = ReplayConfig
    value: Any = None
    for part in path.split("."):
        f = {f.name: f for f in dataclasses.fields(cls)}[part]
        factory = f.default_factory
        value = f.default if factory is dataclasses.MISSING else factory()
        cls = type(value)
    return value


def _check_value(o: Option, value: Any) -> None:
    """Refuse a value of the wrong kind (a study file's ``epochs_audio = 1.5``, ``"x"``,
    ``nan``) or out of the option's bounds."""
    if value is None:
        return
    f = "{" + o.field + "}"
    if o.type in (int, float):
        kinds: tuple[type, ...] = (int,) if o.type is int else (int, float)
        if isinstance(value, bool) or not isinstance(value, kinds):
            want = "a whole number" if o.type is int else "a number"
            raise InvalidSetting(f"{f}: expected {want}, got {value!r}")
        if not math.isfinite(cast(float, value)):
            raise InvalidSetting(f"{f}: expected a finite number, got {value!r}")
    if o.least is not None and value < o.least:
        raise InvalidSetting(f"{f} must be >= {o.least:g}, got {value}")
    if o.most is not None and value > o.most:
        raise InvalidSetting(f"{f} must be <= {o.most:g}, got {value}")


def _validate(c: ReplayConfig) -> None:
    """Refuse values no replay can run with (the messages name the settings by field)."""
    try:
        check_condition(c.condition, "{condition}")
    except ValueError as exc:
        raise InvalidSetting(str(exc)) from None
    if c.reward not in REWARDS:
        raise InvalidSetting(f"{{reward}} {c.reward!r}: expected one of {', '.join(REWARDS)}")
    if c.dataset not in DATASETS:
        raise InvalidSetting(f"{{dataset}} {c.dataset!r}: expected one of {', '.join(DATASETS)}")
    if c.live:  # one person rating in the browser
        for name, value, want in (
            ("reward", c.reward, "web"),
            ("participants", c.participants, 1),
        ):
            if value != want:
                raise InvalidSetting(
                    f"{{live}}: one person tells the stories in the browser; leave {{{name}}} "
                    f"out (it is {want} with {{live}}), not {{{name}}} {value}"
                )
        if c.video:
            raise InvalidSetting(
                "{live}: no story video (the recordings are not constant-rate): {video} off"
            )
        if c.sensing.eyes:
            raise InvalidSetting(
                "{live}: a live participant is perceived from their own camera as they "
                "upload; {sensing.sensing} eyes replays recorded clips in the scene"
            )
    for o in OPTIONS:
        _check_value(o, _get(c, o.field))
    m = c.models
    from nicosim.training.perception import check_synthetic

    check_synthetic(m.actors, m.statements, m.difficulty)
    if c.reward == "web" and c.participants != 1:
        raise InvalidSetting(
            "{reward} web: one participant rates in the browser; use {participants} 1, "
            f"not {c.participants}"
        )
    if (m.dataset, m.data, m.held_out) != ("synthetic", None, ()):
        raise InvalidSetting(
            "{models.dataset}, {models.data} and {models.held_out} follow from {data}, "
            "{dataset} and the participants: leave them at their defaults"
        )
    check_needs(c)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _build(cls: type, doc: Any, where: str, nested: bool = False) -> Any:
    """A (nested) frozen config from plain JSON, tuples from lists; unknown keys refused.

    A setting that cannot be used is named by its field from :class:`ReplayConfig`
    (``{sensing.distance_m}``), after ``where``."""
    if not isinstance(doc, Mapping):
        raise InvalidInput(f"{where}: expected an object")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(doc) - set(fields))
    if unknown:
        key = "{" + unknown[0] + "}"
        what = f"{key}: unknown key; expected one of {sorted(fields)}"
        raise InvalidSetting(what if nested else f"{where}: {what}")
    tables = {"learner": Learner, "models": ModelsConfig, "sensing": SensingConfig}
    kwargs = {}
    for k, v in doc.items():
        if k in tables and cls is ReplayConfig:
            try:
                v = _build(tables[k], v, f"{where}.{k}", nested=True)
            except InvalidSetting as exc:  # its own fields, named from the replay's config
                raise InvalidSetting(f"{where}: {within(exc, k).template}") from None
        elif isinstance(v, list):
            v = tuple(v)
        kwargs[k] = v
    try:
        return cls(**kwargs)
    except InvalidSetting as exc:
        raise (exc if nested else InvalidSetting(f"{where}: {exc.template}")) from None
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
