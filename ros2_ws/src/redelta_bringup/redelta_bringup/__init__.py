"""redelta_bringup: launch files, parameter files and the demo runner."""
