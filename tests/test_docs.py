"""The documentation's facts that can drift from the code: the version in CITATION.cff and the CHANGELOG, the
README's length and its links, the examples' list, and the env pages' generator (docs/_ext/env_pages.py), whose
checks must refuse a docstring that disagrees with the environment."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import yaml

import vkc_gym

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_the_citation_and_the_changelog_carry_the_package_version():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["version"] == vkc_gym.__version__
    assert cff["preferred-citation"]["journal"] == "International Journal of Humanoid Robotics"
    assert f"## [{vkc_gym.__version__}]" in (ROOT / "CHANGELOG.md").read_text()


def test_the_readme_is_short_and_its_links_and_images_exist():
    assert len(README.splitlines()) <= 250
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert local, "the README links no page"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing


def test_the_readme_keeps_the_two_commands():
    assert "make eval   # creates .venv if missing" in README
    assert "make test   # creates .venv if missing" in README


def test_the_examples_readme_lists_every_example():
    listed = set(re.findall(r"`(\w+\.py)`", (ROOT / "examples" / "README.md").read_text()))
    assert listed == {p.name for p in (ROOT / "examples").glob("*.py")}


@pytest.fixture
def env_pages(monkeypatch):
    pytest.importorskip("sphinx", reason="the docs extra is not installed")
    monkeypatch.syspath_prepend(str(ROOT / "docs" / "_ext"))
    sys.modules.pop("env_pages", None)
    import env_pages

    return env_pages


def test_every_env_page_is_generated_with_its_tables(env_pages):
    for env_id in vkc_gym.ENV_IDS:
        page = env_pages.env_page(env_id)
        for section in env_pages.ORDER:
            assert f"\n{section}\n{'-' * len(section)}\n" in page, (env_id, section)
        assert "``weight_multipliers``" in page and "``reference_phase``" in page


def test_the_env_page_generator_refuses_a_docstring_that_disagrees(env_pages):
    import gymnasium as gym
    from sphinx.errors import ExtensionError

    env = gym.make("vkc_gym/TableCarry-v0").unwrapped
    generic = env_pages._generic_descriptions()
    with pytest.raises(ExtensionError, match="not in observation_structure"):
        env_pages._observation_rows("x", env, {"no_such_slice": ["no_such_slice", "3", "text"]}, generic)
    with pytest.raises(ExtensionError, match="size 5"):
        env_pages._observation_rows("x", env, {"wrench_v": ["wrench_v", "5", "text"]}, generic)
    with pytest.raises(ExtensionError, match="no description"):
        env_pages._observation_rows("x", env, {}, {})
    with pytest.raises(ExtensionError, match=r"says \(70,\)"):
        env_pages._check_shape("x", "Observation Space", ["``Box(-inf, inf, (70,), float32)``"], (69,))
    env.close()
