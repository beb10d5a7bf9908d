"""The live compensation loop: stream in, controller, commands out, with a safety watchdog."""
