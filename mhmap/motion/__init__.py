"""mhmap.motion"""
