from vtg_gym.cli_main import run_main
from vtg_gym.report.build import main

run_main(main)
