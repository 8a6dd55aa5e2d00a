"""The FMPy co-simulation harness of the web-tension FMUs (see harness/master.py)."""
