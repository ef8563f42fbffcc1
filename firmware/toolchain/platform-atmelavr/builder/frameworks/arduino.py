"""Builds the Arduino AVR core (cores/arduino and the board's variant) as a library."""

from os.path import isdir, join

from SCons.Script import DefaultEnvironment

env = DefaultEnvironment()
platform = env.PioPlatform()
board = env.BoardConfig()

FRAMEWORK_DIR = platform.get_package_dir("framework-arduino-avr")
assert FRAMEWORK_DIR and isdir(FRAMEWORK_DIR), "framework-arduino-avr package is not installed"
core = board.get("build.core", "arduino")
variant_dir = join(FRAMEWORK_DIR, "variants", board.get("build.variant"))

env.Append(
    CPPDEFINES=[("ARDUINO", 10807), "ARDUINO_ARCH_AVR"],
    CPPPATH=[join(FRAMEWORK_DIR, "cores", core), variant_dir],
    LIBSOURCE_DIRS=[join(FRAMEWORK_DIR, "libraries")],
)

libs = [
    env.BuildLibrary(join("$BUILD_DIR", "FrameworkArduinoVariant"), variant_dir),
    env.BuildLibrary(join("$BUILD_DIR", "FrameworkArduino"), join(FRAMEWORK_DIR, "cores", core)),
]
env.Prepend(LIBS=libs)
