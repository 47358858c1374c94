"""Code generation for flight software: a controller file as C99 source
(docs/controller-export.md)."""
from .c_controller import CExport, export_controller_c, float32_error_bound

__all__ = ["CExport", "export_controller_c", "float32_error_bound"]
