"""The texture quality check: views, structure-from-motion and its scoring, the redesign campaign,
the report.
"""
