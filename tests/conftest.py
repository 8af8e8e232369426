"""Settings for every test: hypothesis draws the same examples on every run and machine."""

from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, print_blob=True)
settings.load_profile("reproducible")
