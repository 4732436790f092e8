"""The `jimi` command-line tool: verbs are discovered from `verb_<name>.py` modules."""
