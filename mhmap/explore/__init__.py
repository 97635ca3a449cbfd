"""mhmap.explore"""
