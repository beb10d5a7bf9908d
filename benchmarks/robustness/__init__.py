"""The fault-injection campaign: bad input, implausible samples, fuzzing, floods, signals, kills."""
