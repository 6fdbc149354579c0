"""Running one scenario: check, instantiate, step through the master, leave a results folder."""
