"""Tests of the tool as a whole: the import layers, the wheel install, output-folder
safety, escaping of names into generated files and the fuzz test of the command line."""
