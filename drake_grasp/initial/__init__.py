"""initial"""
