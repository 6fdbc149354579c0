"""Software dynamometer test bed: an FMI 2.0 and 3.0 co-simulation master on fmpy."""

import logging

__version__ = "0.1.0"

# Modules log to ``logging.getLogger(__name__)``, children of "orchestrator". A library prints
# nothing by itself (no lastResort handler): the CLI attaches one (orchestrator.logs).
logging.getLogger(__name__).addHandler(logging.NullHandler())
