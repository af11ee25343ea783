"""Run configuration: pydantic models with the paper's values (Table tab:hyper) as defaults.

Loaded from config/<task>.yaml; unknown keys and out-of-range values are errors that
name the offending field.
"""
from __future__ import annotations

import math
import socket
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from diseil_ros.core.context import ContextRule
from diseil_ros.core.prioritize import TargetRule
from diseil_ros.paths import config_dir

MAX_EPISODES = 100_000
"""The most episodes one rollout holds: a round's screening rollouts or held-out starts."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class PolicyConfig(_Strict):
    """Behaviour-cloning hyperparameters (shared by the MLP and the CNN)."""

    hidden: int = Field(128, ge=8, le=4096,
                        description="hidden units per layer of the MLP / CNN head")
    train_steps: int = Field(400, ge=1, le=100_000, description="optimizer steps of a fit "
                             "(the fewest, with steps_per_sample)")
    steps_per_sample: float = Field(
        10.0, ge=0.0, le=1000.0, description="a schedule that scales with D: a fit takes "
        "steps_per_sample x its demonstration samples, within [train_steps, max_train_steps]; "
        "0: always train_steps")
    max_train_steps: int = Field(2000, ge=1, le=100_000,
                                 description="the most optimizer steps of a fit (the schedule's cap)")
    batch_size: int = Field(64, ge=1, le=65_536,
                            description="samples per optimizer step")
    learning_rate: float = Field(3e-3, gt=0.0, le=1.0,
                                 description="Adam learning rate")
    weight_decay: float = Field(1e-4, ge=0.0, le=1.0,
                                description="Adam weight decay")
    threads: int = Field(1, ge=1, le=64,
                         description="torch threads of a fit and of inference")
    device: Literal["auto", "cpu", "cuda"] = Field(
        "auto", description="where every policy and gate model runs: auto (CUDA when torch "
                            "sees a device), cpu or cuda")
    augment_symmetries: bool = Field(
        True, description="train on every demonstration sample and its copies under the "
                           "task's symmetries (GridWorld: the 8 rotations and reflections "
                           "of the agent-centred view, moves relabelled)")

    def steps_for(self, samples: int) -> int:
        """Optimizer steps of a fit on ``samples`` demonstration samples (before any
        augmentation)."""
        if self.steps_per_sample == 0:
            return self.train_steps
        scaled = math.ceil(self.steps_per_sample * samples)
        return max(self.train_steps, min(self.max_train_steps, scaled))


class DiffusionConfig(_Strict):
    """The robot tasks' diffusion policy: DDPM training, few-step DDIM sampling, chunks."""

    chunk: int = Field(8, ge=1, le=64, description="actions predicted per inference")
    execute: int = Field(1, ge=1, le=64, description="actions of each sampled chunk executed "
                                                     "before the next sample (at most chunk; "
                                                     "1: a fresh chunk every step)")
    diffusion_steps: int = Field(50, ge=2, le=1000, description="DDPM training steps T")
    sampling_steps: int = Field(4, ge=1, le=1000, description="DDIM steps at rollout")
    hidden: int = Field(256, ge=16, le=4096,
                        description="hidden units of the denoiser")
    denoiser: Literal["mlp", "film"] = Field(
        "mlp", description="mlp: one MLP over [chunk, observation, step]; film: residual blocks "
                           "over the chunk, scaled and shifted by the observation and step "
                           "(policies/denoisers.py)")
    film_blocks: int = Field(3, ge=1, le=32, description="residual blocks of the film denoiser")
    train_steps: int = Field(5000, ge=1, le=1_000_000,
                             description="optimizer steps of a fit")
    batch_size: int = Field(128, ge=1, le=65_536,
                            description="samples per optimizer step")
    learning_rate: float = Field(1e-3, gt=0.0, le=1.0, description="peak learning rate")
    lr_schedule: Literal["cosine", "constant"] = Field(
        "cosine", description="cosine: linear warm-up over warmup_steps, then cosine decay to 0 "
                              "(Diffusion Policy's schedule); constant: the peak rate throughout")
    warmup_steps: int = Field(250, ge=0, le=1_000_000,
                              description="learning-rate warm-up steps")
    weight_decay: float = Field(1e-6, ge=0.0, le=1.0,
                                description="AdamW weight decay")
    loss_samples: int = Field(10, ge=1, le=1000,
                              description="diffusion steps (spread over T) averaged in the "
                                          "per-step loss")
    loss_seed: int = Field(0, ge=0, le=2**31 - 1,
                           description="fixes the loss's noise, so the loss is deterministic")
    threads: int = Field(1, ge=1, le=64,
                         description="torch threads of a fit and of inference")
    prediction: Literal["epsilon", "sample"] = Field(
        "epsilon", description="what the denoiser predicts: the noise (DDPM's epsilon) or the "
                               "clean chunk (Diffusion Policy's prediction_type 'sample'); the "
                               "training and per-step loss compare the same quantity")
    relative_actions: bool = Field(False, description="predict the chunk relative to the "
                                   "task's action origin in the state observation (Push-T: "
                                   "the pusher's position); state observations only")
    normalize_actions: bool = Field(False, description="min-max normalise each chunk step "
                                    "and action dimension to [-1, 1] from the training data")
    ema_decay: float = Field(0.0, ge=0.0, lt=1.0,
                             description="exponential moving average of the weights the policy "
                                         "acts with (0: the last iterate; 0.995 measured no "
                                         "better on Lift from 8 demonstrations)")
    average_last: float = Field(0.0, ge=0.0, lt=1.0,
                                description="act with the uniform average of the weights after "
                                            "each of the fit's last average_last x train_steps "
                                            "steps (stochastic weight averaging; 0: the last "
                                            "iterate; not with ema_decay)")


    @model_validator(mode="after")
    def _execute_within_chunk(self) -> DiffusionConfig:
        if self.execute > self.chunk:
            raise ValueError(f"execute ({self.execute}) cannot exceed chunk ({self.chunk})")
        if self.ema_decay > 0 and self.average_last > 0:
            raise ValueError("ema_decay and average_last are two averages of the weights: "
                             "set one of them")
        return self


class FlagConfig(_Strict):
    """eq:flag: eta is this quantile of the training-loss distribution; K the run length."""

    eta_quantile: float = Field(0.99, gt=0.0, lt=1.0,
                                description="eta is this quantile of the per-step loss on D (eq:flag)")
    run_length: int = Field(2, ge=1, le=1000,
                            description="steps the loss must stay above eta to flag t* (eq:flag)")


class PartitionConfig(_Strict):
    """eq:kstar."""

    min_to_cluster: int = Field(4, ge=3, le=1000,
                                description="fewer failures than this are singletons, not clustered")
    k_cap: int = Field(6, ge=2, le=100,
                       description="the largest k the silhouette sweep tries (eq:kstar)")
    fixed_k: int | None = Field(None, ge=2, le=100,
                                description="a fixed k instead of the silhouette choice (A11); "
                                "unset: adaptive")


class MemoryConfig(_Strict):
    """Cluster memory (see diseil_ros.core.prioritize for the formula)."""

    weight: float = Field(0.5, ge=0.0, le=1.0,
                          description="lambda: how much the cluster memory discounts a "
                          "corrected mode (A1: 0)")
    recency: float = Field(0.8, gt=0.0, le=1.0,
                           description="per-round decay of a memory entry's weight")
    bandwidth: float = Field(1.0, gt=0.0, le=100.0,
                             description="kernel bandwidth matching a mode to memory, in standardized units")


class PrescribeConfig(_Strict):
    """Prescribe (eq:verify) and the context set it is given (eq:context)."""

    kappa: int = Field(3, ge=1, le=50,
                       description="the most cited failures in the context set S")
    j_max: int = Field(5, ge=1, le=100,
                       description="prescription attempts before the fallback rule (eq:verify)")
    prescriber: Literal["coverage", "representative", "language_model"] = Field(
        "coverage", description="coverage: the deterministic rule, the SELECT or BRIDGE of "
        "the target mode least covered by D (core.bridge); representative: SELECT the "
        "target's representative (A4); language_model: the reasoning stack's prescription "
        "model")
    label_failures: bool = Field(
        False, description="label cited failures with the reasoning stack even when the "
        "prescriber is the deterministic rule (A4 keeps labelling)")
    bridging: bool = Field(True, description="offer BRIDGE where the store allows it (A7: false)")
    context_rule: ContextRule = Field("full", description="context-set composition (A9, A12)")
    target_rule: TargetRule = Field(
        "severity", description="the target mode: severity (eq:target, the arg-max of the "
        "memory-adjusted severity among the largest modes) or a draw, P(C) by size "
        "(size_sampled), by size x severity (size_severity_sampled) or uniform "
        "(uniform_mode); core.prioritize")

    @property
    def uses_models(self) -> bool:
        return self.prescriber == "language_model" or self.label_failures


class ReasoningConfig(_Strict):
    """The VLM / PM stack over an OpenAI-compatible server (vLLM in production).

    ``server`` picks how structured outputs are sent: ``vllm`` (>= 0.12) takes a JSON
    schema in ``response_format`` and ``structured_outputs`` (regex) in the request body;
    ``llama_cpp`` (llama-cpp-python's server, used by the tests) takes a JSON schema in a
    ``json_object`` response format and a GBNF ``grammar``. The API key is read from the
    environment variable named by ``api_key_env`` (never from a file).
    """

    base_url: str = Field("http://127.0.0.1:8000/v1", min_length=1,
                          description="the OpenAI-compatible server's base URL")
    server: Literal["vllm", "llama_cpp"] = Field(
        "vllm", description="how structured outputs are sent: vllm or llama_cpp")
    api_key_env: str = Field("DISEIL_LLM_API_KEY", min_length=1,
                             description="the environment variable holding the API key")
    pm_model: str = Field("Qwen/Qwen3-32B", min_length=1,
                          description="the prescription model's name on the server")
    vlm_model: str = Field("Qwen/Qwen3-VL-32B-Instruct", min_length=1,
                           description="the vision-language model's name on the server")
    use_vlm: bool = Field(True, description="describe cited failures from frames (A5: false)")
    use_constraints: bool = Field(True, description="the constraint store in prompts and "
                                  "checks (A6: false)")
    thinking: bool = Field(False, description="Qwen3 thinking, via chat_template_kwargs")
    timeout_s: float = Field(120.0, gt=0.0, le=3600.0,
                             description="seconds one model call may take")
    max_retries: int = Field(2, ge=0, le=10,
                             description="retries of a call that failed to arrive")
    temperature: float = Field(0.0, ge=0.0, le=2.0,
                               description="sampling temperature of every call")
    request_seed: int = Field(0, ge=0, le=2**31 - 1,
                              description="the seed sent with every call")
    max_tokens_perception: int = Field(256, ge=16, le=32_768,
                                       description="completion-token cap of a perception call")
    max_tokens_labelling: int = Field(160, ge=16, le=32_768,
                                      description="completion-token cap of a labelling call")
    max_tokens_prescription: int = Field(320, ge=16, le=32_768,
                                         description="completion-token cap of a prescription call")


class TeacherConfig(_Strict):
    """The teacher station (``expert: teacher``): a person answers the requests."""

    idle_timeout_s: float = Field(0.0, ge=0.0, le=86_400.0,
                                  description="seconds a request may wait for the teacher's "
                                              "answer before it counts as declined (timed "
                                              "out); 0 waits for as long as it takes")


class RunConfig(_Strict):
    task: str = Field("gridworld",
                      description="gridworld, pusht (the paper's starts), pusht_full, lift, door or wipe")
    obs: Literal["state", "image"] = Field("state",
                                           description="what the policy observes")
    method: str = Field("diseil",
                        description="the acquisition method (diseil, a baseline, a control, a knockout)")
    budget: int = Field(20, ge=0, le=1_000_000,
                        description="B, counted in budget_unit")
    budget_unit: Literal["demonstrations", "expert_steps", "teacher_seconds"] = Field(
        "demonstrations", description="what B counts: demonstrations (the paper's), steps the "
                                      "expert controlled (the last demonstration is cut at the "
                                      "steps left), or the teacher's seconds (the last one may "
                                      "run over)")
    seed: int = Field(0, ge=0, le=2**31 - 1,
                      description="the run's seed: D0, resets, the policy's fits and the method's draws")
    d0_size: int = Field(3, ge=1, le=10_000, description="|D0|: the default task's (GridWorld) "
                         "validation success nearest 50 %")
    rollouts_per_round: int = Field(60, ge=1, le=MAX_EPISODES,
                                    description="screening rollouts per round (failures come from these)")
    evaluate_on: Literal["heldout", "validation"] = Field(
        "heldout", description="the starts each round's success rate is measured on: the "
                               "held-out set (reported numbers), or the validation set "
                               "(choosing a rule or a setting; results/README.md, protocol)")
    heldout_limit: int | None = Field(None, ge=1, le=MAX_EPISODES,
                                      description="evaluate on the first N held-out starts only "
                                                  "(small CPU runs of the robot tasks)")
    policy: PolicyConfig = PolicyConfig()
    diffusion: DiffusionConfig = DiffusionConfig()
    flag: FlagConfig = FlagConfig()
    partition: PartitionConfig = PartitionConfig()
    memory: MemoryConfig = MemoryConfig()
    prescribe: PrescribeConfig = PrescribeConfig()
    reasoning: ReasoningConfig = ReasoningConfig()
    expert: Literal["scripted", "teacher"] = Field(
        "scripted", description="who demonstrates: the task's scripted oracle, or a teacher at "
                                "the station (diseil teach) answering through ROS services")
    teacher: TeacherConfig = TeacherConfig()


class ConfigError(ValueError):
    pass


def claimed_port(port: int, host: str = "127.0.0.1") -> socket.socket:
    """A socket bound to ``host:port`` (SO_REUSEADDR: a closed server's TIME_WAIT is no port
    in use), or a ConfigError naming --port: a command that serves checks its port before it
    prints an address or loads anything."""
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((host, port))
    except OSError as err:
        listener.close()
        raise ConfigError(f"--port {port}: {host}:{port} cannot be served ({err.strerror}); "
                          "choose another port with --port") from None
    return listener


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def unwrap_ros_parameters(data: dict[str, Any]) -> dict[str, Any]:
    """Accept a ROS 2 parameter file (``/**: {ros__parameters: ...}``) as well as a plain mapping.

    Only the wildcard section is read: a run config is the same for every node.
    """
    if len(data) == 1:
        (key, section), = data.items()
        if isinstance(section, dict) and set(section) == {"ros__parameters"}:
            if key not in ("/**", "**"):
                raise ConfigError(f"a run config uses the '/**' section, not {key!r}")
            inner = section["ros__parameters"]
            return dict(inner) if isinstance(inner, dict) else {}
    return data


def to_ros_parameters(cfg: RunConfig) -> dict[str, Any]:
    """The run config as a ROS 2 parameter file mapping (None values left out)."""
    def clean(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items() if v is not None}
        return value
    return {"/**": {"ros__parameters": clean(cfg.model_dump())}}


def flatten(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"a": {"b": 1}} -> {"a.b": 1}: ROS parameter names for a nested config."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif value is not None:
            out[name] = value
    return out


def unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def validate_config(data: dict[str, Any], source: str = "config") -> RunConfig:
    try:
        return RunConfig.model_validate(data)
    except ValidationError as err:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors())
        raise ConfigError(f"invalid {source}: {problems}") from err


def load_config(path: str | Path | None = None, task: str = "gridworld",
                overrides: dict[str, Any] | None = None) -> RunConfig:
    """Read ``path`` (default config/<task>.yaml), apply ``overrides``, validate."""
    if path is None and not (config_dir() / f"{task}.yaml").is_file():
        known = ", ".join(sorted(p.stem for p in config_dir().glob("*.yaml")))
        raise ConfigError(f"unknown task {task!r}; the tasks are: {known}")
    path = Path(path) if path is not None else config_dir() / f"{task}.yaml"
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except OSError as err:
        raise ConfigError(f"cannot read config {path}: {err.strerror}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or "not YAML"
        raise ConfigError(f"config {path} is not valid YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config {path} must be a mapping, got {type(data).__name__}")
    data = unwrap_ros_parameters(data)
    data = _merge(data, overrides or {})
    return validate_config(data, f"config {path}")


def with_overrides(cfg: RunConfig, changes: dict[str, Any]) -> RunConfig:
    """``cfg`` with dotted-name overrides applied (``{"memory.weight": 0.0}``), validated:
    the one spelling of an override, for ``--set`` and for the registry's knockouts."""
    return validate_config(_merge(cfg.model_dump(), unflatten(changes)), "overrides")
