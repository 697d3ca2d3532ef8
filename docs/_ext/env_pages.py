"""One page per environment, written at build time from the environment itself (Gymnasium's layout).

For every registered id the page is built from two sources that cannot drift apart:

- the environment class's docstring, section by section (``## Description``, ``## Rewards``, ``## Starting State``,
  ``## Episode End``, ``## Arguments``, ``## Version History``), which is also what ``help(env)`` prints;
- an instance made by ``gym.make(id)`` with the registered arguments, for both robots: the action table from its
  residual's weight groups (:data:`vkc_gym.residual.WEIGHT_GROUPS`: group, the configuration fields it scales, its
  range) and the observation table from its ``observation_structure`` (name, indices, size).

The observation table's descriptions come from the docstring's own table (the class's, else the shared one in
:mod:`vkc_gym.envs.observation`). The build fails when the two disagree: a slice without a description, a
described name the env does not have, a size or a ``(N,)`` space shape in the docstring that is not the env's, or
a robot whose spaces differ from the PR2's.
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path

from docstring_md import list_table, sections, split_table, to_rst
from sphinx.errors import ExtensionError

#: env id → page name, in the docs' order
PAGES = {
    "vkc_gym/TableCarry-v0": "table_carry",
    "vkc_gym/TableCarryJ-v0": "table_carry_j",
    "vkc_gym/LissajousTrace-v0": "lissajous_trace",
    "vkc_gym/VelocityWave-v0": "velocity_wave",
}
ROBOTS = ("pr2", "tiago_dual")
#: a role with a target written without ``~`` or a title: ``:meth:`default_config```
REF = re.compile(r":(\w+):`([A-Za-z_][\w.]*)`")
ORDER = ("Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End", "Arguments",
         "Version History")  # fmt: skip


def _fail(env_id: str, msg: str):
    raise ExtensionError(f"env page {env_id}: {msg}")


def _check_shape(env_id: str, what: str, lines: list[str], shape: tuple[int, ...]):
    """The first ``(N,)`` in a docstring section must be the space's shape."""
    m = re.search(r"\((\d+),\)", "\n".join(lines))
    if m and int(m.group(1)) != shape[0]:
        _fail(env_id, f"the docstring's {what} says ({m.group(1)},), the registered env has {shape}")


def _generic_descriptions() -> dict[str, str]:
    from vkc_gym.envs import observation

    rows, _, _ = split_table(inspect.getdoc(observation).splitlines())
    return {r[0]: r[2] for r in rows if r[0] and not r[0].startswith("(")}


def _action_rows(env) -> list[list[str]]:
    from vkc_gym.residual import WEIGHT_GROUPS

    rows = []
    for k, (g, r) in enumerate(zip(env.residual.groups, env.residual.ranges)):
        grp = WEIGHT_GROUPS[g]
        owner = "env argument " if grp.target == "env" else "ControllerConfig."
        scales = ", ".join(f"``{owner}{field}``" + ("" if p == 1 else f" × m^{p:g}") for field, p in grp.fields)
        rows.append([str(k), f"``{g}``", grp.description, scales, f"{r:g}"])
    return rows


def _observation_rows(env_id: str, env, described: dict[str, list[str]], generic: dict[str, str]) -> list[list[str]]:
    st = env.observation_structure
    for name, row in described.items():
        if name not in st:
            _fail(env_id, f"the docstring describes {name!r}, which is not in observation_structure {list(st)}")
        size = row[1]
        n = st[name].stop - st[name].start
        if size.isdigit() and int(size) != n:
            _fail(env_id, f"the docstring gives {name!r} size {size}, observation_structure has {n}")
    rows = []
    for name, sl in st.items():
        text = described[name][2] if name in described else generic.get(name)
        if not text:
            _fail(env_id, f"observation slice {name!r} has no description in the docstring")
        rows.append([f"``{name}``", f"{sl.start}–{sl.stop - 1}" if sl.stop - sl.start > 1 else str(sl.start),
                     str(sl.stop - sl.start), text])  # fmt: skip
    return rows


def _common_argument_text() -> dict[str, str]:
    """``{argument: text}`` from :class:`~vkc_gym.envs.base.VKCEnv`'s "Common arguments" list (``name: text`` or
    ``a, b: text`` entries with hanging continuation lines)."""
    from vkc_gym.envs.base import VKCEnv

    lines = inspect.getdoc(VKCEnv).splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Common arguments"))
    entries: list[list[str]] = []
    for ln in lines[start + 1 :]:
        if not ln.strip():
            break
        indent = len(ln) - len(ln.lstrip())
        if indent == 4:
            entries.append([ln.strip()])
        elif entries:
            entries[-1].append(ln.strip())
    out: dict[str, str] = {}
    texts = []
    for entry in entries:
        # the docstring's own references are relative to vkc_gym.envs.base: qualify them for the env pages
        text = REF.sub(qualifier(VKCEnv), " ".join(entry))
        names, _, rest = text.partition(": ")
        texts.append((names.split(",")[0].strip(), text))
        for name in (n.strip() for n in names.split(",")):
            if name.isidentifier():
                out[name] = rest
    # an argument described inside another's entry ("frame_skip: ...; physics_timestep [s] ..."): point there
    for first, text in texts:
        for name in re.findall(r"(?<![-\w])[a-z][a-z_]*\b", text):  # only argument names are ever looked up
            out.setdefault(name, f"with ``{first}``")
    return out


def qualifier(cls):
    """A ``re.sub`` function that makes a docstring's references relative to ``cls`` and its module absolute: a
    member of ``cls``, a name its module imports (at its defining module), or a name of the module itself."""
    module = sys.modules[cls.__module__]

    def qualify(m: re.Match) -> str:
        role, target = m.group(1), m.group(2)
        head, _, rest = target.partition(".")
        if hasattr(cls, head):
            full = f"{cls.__module__}.{cls.__qualname__}.{target}"
        elif head in vars(module) and hasattr(vars(module)[head], "__qualname__"):
            obj = vars(module)[head]
            full = f"{getattr(obj, '__module__', cls.__module__)}.{obj.__qualname__}" + (f".{rest}" if rest else "")
        elif head in ("controller", "vkc_gym", "training", "evaluation"):
            return m.group(0)
        else:
            full = f"{cls.__module__}.{target}"
        return f":{role}:`~{full}`"

    return qualify


def qualified(cls, lines: list[str]) -> list[str]:
    """``lines`` of ``cls``'s docstring with its relative references made absolute (:func:`qualifier`)."""
    sub = qualifier(cls)
    return [REF.sub(sub, line) for line in lines]


def _default(value) -> str:
    text = repr(value)
    return f"``{text if len(text) <= 40 else text[:37] + '...'}``"


def _argument_rows(cls, spec_kwargs: dict) -> tuple[list[list[str]], list[list[str]]]:
    """The task class's own constructor arguments and the common ones (:class:`~vkc_gym.envs.base.VKCEnv`'s it does
    not override): ``[name, default, registered]`` rows, the common ones with their docstring text too."""
    from vkc_gym.envs.base import VKCEnv

    common_text = _common_argument_text()
    own = inspect.signature(cls.__init__).parameters

    def rows(params, with_text: bool, skip=()) -> list[list[str]]:
        out = []
        for name, par in params.items():
            if name == "self" or par.kind in (par.VAR_KEYWORD, par.VAR_POSITIONAL) or name in skip:
                continue
            row = [f"``{name}``", "(required)" if par.default is par.empty else _default(par.default),
                   _default(spec_kwargs[name]) if name in spec_kwargs else "—"]  # fmt: skip
            out.append([*row, common_text.get(name, "")] if with_text else row)
        return out

    return rows(own, False), rows(inspect.signature(VKCEnv.__init__).parameters, True, skip=set(own))


def env_page(env_id: str) -> str:
    import gymnasium as gym

    import vkc_gym  # noqa: F401  (registers the ids)

    spec = gym.spec(env_id)
    envs = {robot: gym.make(env_id, robot=robot) for robot in ROBOTS}
    env = envs["pr2"].unwrapped
    for robot, e in envs.items():
        u = e.unwrapped
        if u.observation_space.shape != env.observation_space.shape or u.action_space.shape != env.action_space.shape:
            _fail(env_id, f"robot {robot!r} has other spaces than the PR2's")
        if list(u.observation_structure) != list(env.observation_structure):
            _fail(env_id, f"robot {robot!r} has another observation_structure than the PR2's")
    cls = type(env)
    doc = sections("\n".join(qualified(cls, inspect.getdoc(cls).splitlines())))
    missing = [s for s in ORDER if s not in doc and s not in ("Action Space", "Observation Space")]
    if missing:
        _fail(env_id, f"the class docstring has no section {missing}")
    generic = _generic_descriptions()
    obs_rows, obs_before, obs_after = split_table(doc.get("Observation Space", []))
    described = {r[0]: r for r in obs_rows if r[0]}
    _check_shape(env_id, "Observation Space", obs_before, env.observation_space.shape)
    _check_shape(env_id, "Action Space", doc.get("Action Space", []), env.action_space.shape)

    title = env_id
    kwargs = ", ".join(f"``{k}={v!r}``" for k, v in spec.kwargs.items()) or "none"
    out = [
        f".. This page is generated by docs/_ext/env_pages.py from {cls.__module__}.{cls.__name__}; do not edit.",
        "",
        f".. currentmodule:: {cls.__module__}",
        "",
        title,
        "=" * len(title),
        "",
        ".. list-table::",
        "",
        f"   * - Class\n     - :class:`{cls.__module__}.{cls.__name__}`",
        f"   * - Action space\n     - ``{env.action_space}``",
        f"   * - Observation space\n     - ``{env.observation_space}``",
        f"   * - Registered arguments\n     - {kwargs}",
        f"   * - ``max_episode_steps``\n     - {spec.max_episode_steps} ({spec.max_episode_steps * env.dt:g} s at "
        f"``env.dt = {env.dt:g} s``)",
        f"   * - Robots\n     - {', '.join(f'``robot={r!r}``' for r in ROBOTS)} (the same spaces; checked when this"
        " page is built)",
        f"   * - Make\n     - ``gym.make({env_id!r})`` after ``import vkc_gym``",
        "",
    ]
    for section in ORDER:
        out += [section, "-" * len(section), ""]
        if section == "Action Space":
            out += [
                f"``{env.action_space}``, one component per weight group of the residual (a log-scale multiplier "
                "``m = r**a``; ``a = 0`` is the analytic controller). This table is read from the registered env's "
                "``env.unwrapped.residual`` (groups in action order) and :data:`vkc_gym.residual.WEIGHT_GROUPS`:",
                "",
                *list_table(["index", "group", "meaning", "scales", "range r"], _action_rows(env), [6, 18, 22, 40, 8]),
            ]
            out += to_rst(doc.get("Action Space", []))
        elif section == "Observation Space":
            out += [
                f"``{env.observation_space}``. The slices of ``env.unwrapped.observation_structure`` (name → "
                "slice of the flat vector), read from the registered env:",
                "",
                *list_table(
                    ["name", "indices", "size", "content"],
                    _observation_rows(env_id, env, described, generic),
                    [18, 8, 6, 60],
                ),
                "",
            ]
            out += to_rst(obs_after)
        elif section == "Arguments":
            own, common = _argument_rows(cls, spec.kwargs)
            out += [
                "Read from the constructors' signatures (*default*: the class's; *registered*: what ``gym.make`` "
                "passes unless you give the argument). This task's own:",
                "",
                *list_table(["argument", "default", "registered"], own, [30, 40, 30]),
                *to_rst(doc[section]),
                "",
                "The common arguments (:class:`~vkc_gym.envs.base.VKCEnv`; their text is its docstring's):",
                "",
                *list_table(["argument", "default", "registered", "meaning"], common, [22, 16, 12, 50]),
            ]
        else:
            out += to_rst(doc[section])
        out.append("")
    for e in envs.values():
        e.close()
    return "\n".join(out) + "\n"


def index_page() -> str:
    import gymnasium as gym

    lines = [
        ".. This page is generated by docs/_ext/env_pages.py; do not edit.",
        "",
        "Environments",
        "============",
        "",
        "``import vkc_gym`` registers three Gymnasium environments. Each one runs the analytic VKC controller as its "
        "base policy; the action is a residual on the controller's weights (zero: the analytic controller). Every "
        'id takes ``robot="pr2"`` (default) or ``robot="tiago_dual"``.',
        "",
    ]
    rows = []
    for env_id, page in PAGES.items():
        spec = gym.spec(env_id)
        first = (inspect.getdoc(_entry(spec.entry_point)) or "").strip()
        cls_mod = _module_of(spec.entry_point)
        summary = (inspect.getdoc(cls_mod) or "").splitlines()[0].split(":", 1)[-1].strip()
        del first
        rows.append([f":doc:`{env_id} <{page}>`", summary, str(spec.max_episode_steps)])
    lines += list_table(["id", "task", "max_episode_steps"], rows, [28, 60, 12])
    lines += [".. toctree::", "   :hidden:", "", *[f"   {p}" for p in PAGES.values()], ""]
    return "\n".join(lines)


def _entry(entry_point: str):
    mod, name = entry_point.split(":")
    return getattr(__import__(mod, fromlist=[name]), name)


def _module_of(entry_point: str):
    mod = entry_point.split(":")[0]
    return __import__(mod, fromlist=["_"])


def generate(app) -> None:
    out = Path(app.srcdir) / "_generated" / "envs"
    out.mkdir(parents=True, exist_ok=True)
    _write(out / "index.rst", index_page())
    for env_id, page in PAGES.items():
        _write(out / f"{page}.rst", env_page(env_id))
    import vkc_gym

    if set(vkc_gym.ENV_IDS) != set(PAGES):
        raise ExtensionError(f"registered ids {vkc_gym.ENV_IDS} are not the pages' {list(PAGES)}")


def _write(path: Path, text: str) -> None:
    """Write only when the text changed, so Sphinx rebuilds only what changed."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def setup(app):
    app.connect("builder-inited", generate)
    return {"version": "1", "parallel_read_safe": True}
