"""The package's version (``crowdnav_env.__version__``), recorded in the datasets."""

__version__ = "0.1.0"
