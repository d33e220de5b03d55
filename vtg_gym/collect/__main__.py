from vtg_gym.collect.cli import main
from vtg_gym.cli_main import run_main

run_main(main)
