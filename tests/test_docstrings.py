"""The public API's docstrings document what they must (numpydoc's validation): every parameter
with a description, every return value, a docstring on every public method and property.

Checked: the content codes below. Not checked: numpydoc's layout rules for the summary (the
project opens docstrings with a summary of up to two lines, SS06/GL02/SS05) and the optional
sections (See Also, Examples, Extended Summary).
"""

from __future__ import annotations

import inspect
from typing import Protocol

import pytest

validate = pytest.importorskip("numpydoc.validate").validate

import dmpkit  # noqa: E402
import dmpkit.clik  # noqa: E402
import dmpkit.layout  # noqa: E402
import dmpkit.metrics  # noqa: E402
import dmpkit.quaternion  # noqa: E402
import dmpkit.robots  # noqa: E402
import dmpkit.runners  # noqa: E402
import dmpkit.sim  # noqa: E402
import dmpkit.study.claims  # noqa: E402
import dmpkit.study.evidence  # noqa: E402
import dmpkit.study.figures  # noqa: E402
import dmpkit.study.generator  # noqa: E402
import dmpkit.study.mc  # noqa: E402

#: numpydoc codes that say something is missing or wrong in the content.
CONTENT_CHECKS = {
    "GL08",  # no docstring
    "PR01",  # a parameter not documented
    "PR02",  # a documented parameter that does not exist
    "PR03",  # parameters in the wrong order
    "PR04",  # a parameter without a type
    "PR06",  # a type spelled in a non-standard way
    "PR07",  # a parameter without a description
    "PR10",  # a missing space before the colon
    "RT01",  # no Returns section
    "RT02",  # only a type where a name is expected
    "RT03",  # a return value without a description
    "YD01",  # no Yields section of a generator
}
MODULES = (
    dmpkit,
    dmpkit.clik,
    dmpkit.layout,
    dmpkit.metrics,
    dmpkit.quaternion,
    dmpkit.robots,
    dmpkit.runners,
    dmpkit.sim,
    dmpkit.study.claims,
    dmpkit.study.evidence,
    dmpkit.study.figures,
    dmpkit.study.generator,
    dmpkit.study.mc,
)


def public_api() -> list[str]:
    names: list[str] = []
    seen: set[str] = set()
    for mod in MODULES:
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if inspect.isclass(obj) and issubclass(obj, Warning):
                continue
            qual = f"{obj.__module__}.{obj.__qualname__}"
            if qual in seen:
                continue
            seen.add(qual)
            # a protocol is never constructed: its methods are the documentation
            if not (inspect.isclass(obj) and Protocol in obj.__mro__):
                names.append(qual)
            if inspect.isclass(obj):
                for key, member in vars(obj).items():
                    if key.startswith("_"):
                        continue
                    if inspect.isfunction(member) or isinstance(
                        member, (property, classmethod, staticmethod)
                    ):
                        names.append(f"{qual}.{key}")
    return names


API = public_api()


def test_the_public_api_is_found():
    assert len(API) > 100
    assert "dmpkit.dmp.point.DMP.rollout" in API and "dmpkit.clik.loop.track" in API


@pytest.mark.parametrize("name", API)
def test_docstring_documents_everything(name):
    errors = [(c, m) for c, m in validate(name)["errors"] if c in CONTENT_CHECKS]
    assert not errors, errors
