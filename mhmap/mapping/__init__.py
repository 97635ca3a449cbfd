"""mhmap.mapping"""
