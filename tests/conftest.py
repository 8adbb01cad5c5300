import os

import matplotlib
from hypothesis import HealthCheck, settings

# the tests draw into files: the Agg backend (no window), chosen here as the CLI chooses it where it draws;
# no library, studies or plotting module chooses one
matplotlib.use("Agg")

settings.register_profile("ci", max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
