"""mhmap.viz"""
