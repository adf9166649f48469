"""The C package's templates: package data found as files, every placeholder filled."""

import os
import re
import string
from importlib import resources

import pytest

from rpm_casadi.codegen.package import TEMPLATES, fill_template, package_texts, template_text
from rpm_casadi.description import Parameters

#: ``${...}`` that the filled files may keep: the build tool's own variables, not placeholders.
OWN_VARIABLES = {"CMakeLists.txt": {"CMAKE_CURRENT_SOURCE_DIR"}}


def _placeholders(text: str) -> set[str]:
    found = set()
    for m in string.Template.pattern.finditer(text):
        if m.group("invalid") is not None:
            raise AssertionError(f"a stray $ at offset {m.start()}: write $$ for a literal $")
        name = m.group("named") or m.group("braced")
        if name:
            found.add(name)
    return found


@pytest.mark.parametrize("name", sorted(TEMPLATES))
def test_template_is_a_file_of_the_package(name):
    path = resources.files("rpm_casadi.codegen").joinpath("templates", TEMPLATES[name])
    assert path.is_file()
    assert _placeholders(template_text(name)), f"{name}: a template without placeholders"


@pytest.mark.parametrize("params", [Parameters(), Parameters(m_platform=0.5, L=0.3)])
def test_every_placeholder_is_filled(params):
    texts = package_texts(params)
    for name in TEMPLATES:
        names = _placeholders(template_text(name))
        left = set(re.findall(r"\$\{(\w+)\}", texts[name]))
        assert left <= OWN_VARIABLES.get(name, set()), f"{name}: unfilled {left}"
        assert not left & names
    assert f"{params.L!r} m: no link reaches" in texts["example.c"]


def test_a_missing_value_is_an_error_not_a_hole():
    with pytest.raises(KeyError):
        fill_template("Makefile", basename="x")  # no cflags


@pytest.mark.parametrize("parametric", [False, True])
@pytest.mark.parametrize("existing", [False, True])
def test_a_failed_write_leaves_no_folder_and_no_file_changed(tmp_path, monkeypatch, parametric, existing):
    """A full file system at the second file: a new folder is not left behind (empty or half written);
    in an existing folder every old file stays as it was and no temporary is left."""
    import errno

    from rpm_casadi.codegen import package
    from rpm_casadi.codegen.parametric import write_parametric_package
    from rpm_casadi.io import atomic

    out = tmp_path / "pkg"
    if existing:
        out.mkdir()
        (out / "README.md").write_text("mine\n")
        (out / "rpm_casadi_gen.h").write_text("old header\n")
    calls = []
    real = atomic.write_text

    def full(path, text):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, text)

    monkeypatch.setattr(package, "write_text", full)
    monkeypatch.setattr(atomic, "write_text", full)
    with pytest.raises(OSError, match="No space left"):
        write_parametric_package(out) if parametric else package.write_package(out)
    assert len(calls) == 2
    if existing:
        assert sorted(os.listdir(out)) == ["README.md", "rpm_casadi_gen.h"]
        assert (out / "README.md").read_text() == "mine\n" and (out / "rpm_casadi_gen.h").read_text() == "old header\n"
    else:
        assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == (["pkg"] if existing else [])  # no temporary folder left either
