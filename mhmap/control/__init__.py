"""mhmap.control"""
