"""mhmap.filter"""
