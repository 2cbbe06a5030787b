import sys

from his.cli import main

sys.exit(main())
