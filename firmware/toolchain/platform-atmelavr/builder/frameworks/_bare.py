"""No framework: nothing beyond the compiler flags set in main.py."""
Import("env")
