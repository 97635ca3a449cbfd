"""mhmap.sensing"""
