"""Reports: figures saved as PNG and one self-contained HTML page per run."""

from .html import Report

__all__ = ["Report"]
