# Command-line tests run the installed-in-tree fbrl binary.
