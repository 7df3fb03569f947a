"""Every error the package raises on purpose is a TeschargeError (a caller catches them all; the CLI prints one line).

The source is read: a bare ``raise ValueError(...)``, ``TypeError`` or ``FileNotFoundError`` in the package would
escape ``except TeschargeError`` and reach the user as an internal error. The subclasses keep the built-in
classes as bases, so ``except ValueError`` still works.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

import tescharge
from tescharge.errors import InputError, InputTypeError, MissingFileError, TeschargeError

PKG = Path(tescharge.__file__).resolve().parent
PLAIN = re.compile(r"raise (ValueError|TypeError|FileNotFoundError|KeyError)\(")


def test_no_plain_builtin_raises():
    found = [f"{p.relative_to(PKG)}:{i}: {line.strip()}" for p in sorted(PKG.rglob("*.py"))
             for i, line in enumerate(p.read_text().splitlines(), 1) if PLAIN.search(line)]
    assert not found, "raise a TeschargeError subclass instead:\n" + "\n".join(found)


@pytest.mark.parametrize("cls, base", [(InputError, ValueError), (InputTypeError, TypeError),
                                       (MissingFileError, FileNotFoundError)])
def test_subclasses_keep_the_builtin_base(cls, base):
    assert issubclass(cls, TeschargeError) and issubclass(cls, base)


def test_a_library_error_is_one_line_with_exit_2(tmp_path, capsys):
    from tescharge.cli import main

    with pytest.raises(SystemExit) as e:
        main(["plan", "--date", "2025-07-15", "--mode", "fixed", "--set", "robust.margin_scale=9", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.startswith("tescharge: error: ") and "\n" not in err
