import sys

from irljax.cli import main

sys.exit(main())
