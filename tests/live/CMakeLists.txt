# The live runner and its preview (live/).
