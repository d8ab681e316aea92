import sys

from stoch_pi.cli import main

sys.exit(main())
