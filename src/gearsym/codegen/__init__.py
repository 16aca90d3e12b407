"""Code generation: the symbolic layer's closed forms rendered into NumPy modules and C99
sources through the Jinja2 templates in ``templates/``."""

from __future__ import annotations

from .render import (
    REGENERATE_BUILTINS,
    architecture_files,
    builtin_files,
    module_name,
    render_c,
    render_cform,
    render_init,
    render_numpy,
    render_vehicle,
    write,
)

__all__ = ["REGENERATE_BUILTINS", "architecture_files", "builtin_files", "module_name",
           "render_c", "render_cform", "render_init", "render_numpy", "render_vehicle", "write"]
