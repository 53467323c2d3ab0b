"""The command line: ``cli`` parses the arguments (without loading Warp) and dispatches to one module
per command, which turns options into library calls and their results into text or JSON."""
