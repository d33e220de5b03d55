import sys

from vtg_gym.collect.cli import main

sys.exit(main())
