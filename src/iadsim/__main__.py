import sys

from iadsim.cli import main

sys.exit(main())
