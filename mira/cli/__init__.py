"""The command line: parses arguments and calls library functions (nothing else imports it).
"""
