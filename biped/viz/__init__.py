"""Figures, reports and videos. The only subpackage that imports matplotlib; never imports ``apps`` or ``learning``."""
