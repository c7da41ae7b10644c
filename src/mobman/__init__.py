"""mobman"""
