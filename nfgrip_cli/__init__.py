"""nfgrip: neurofuzzy grip control from declarative rule-base files."""

__version__ = "0.1.0"
