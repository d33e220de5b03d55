import sys

from vtg_gym.benchmark.cli import main

sys.exit(main())
