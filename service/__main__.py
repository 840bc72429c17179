"""`python -m service ...` is the `vaora` command (`service.commands.main`)."""

import sys

from service.commands.main import main

sys.exit(main())
