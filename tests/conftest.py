import os

from hypothesis import HealthCheck, settings

# Deterministic property tests everywhere (CI and local); RADARLOC_HYPOTHESIS=dev explores.
settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("RADARLOC_HYPOTHESIS", "ci"))
