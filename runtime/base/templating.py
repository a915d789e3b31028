"""The Jinja2 environment for every generated text file (thin templates, strict)."""

from __future__ import annotations

import jinja2

from runtime.base.banner import comment_text, markdown_code, markdown_text, xml_text
from runtime.base.paths import TEMPLATES_DIR
from runtime.base.user_text import markdown_quote


def environment() -> jinja2.Environment:
    """StrictUndefined, trim_blocks, lstrip_blocks, keep_trailing_newline (docs/ARCHITECTURE.md);
    the escaping filters of :mod:`runtime.base.banner`: ``comment(style)``, ``md_code``,
    ``md_text``, ``xml``; ``md_quote`` (:mod:`runtime.base.user_text`)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES_DIR)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters.update(
        comment=comment_text,
        md_code=markdown_code,
        md_text=markdown_text,
        xml=xml_text,
        md_quote=markdown_quote,
    )
    return env


def render(template: str, **context: object) -> str:
    """Render ``templates/<template>`` with ``context``."""
    return environment().get_template(template).render(**context)
