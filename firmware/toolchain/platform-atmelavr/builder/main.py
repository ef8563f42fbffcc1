"""Build, size and upload rules for AVR boards with the Debian avr-gcc toolchain."""

from os.path import join

from SCons.Script import (AlwaysBuild, Builder, Default, DefaultEnvironment)

env = DefaultEnvironment()
board = env.BoardConfig()
mcu = board.get("build.mcu")

env.Replace(
    AR="avr-gcc-ar",
    AS="avr-gcc",
    CC="avr-gcc",
    CXX="avr-g++",
    GDB="avr-gdb",
    OBJCOPY="avr-objcopy",
    RANLIB="avr-gcc-ranlib",
    SIZETOOL="avr-size",
    ARFLAGS=["rc"],
    SIZEPROGREGEXP=r"^(?:\.text|\.data|\.bootloader)\s+(\d+).*",
    SIZEDATAREGEXP=r"^(?:\.data|\.bss|\.noinit)\s+(\d+).*",
    SIZEEEPROMREGEXP=r"^(?:\.eeprom)\s+(\d+).*",
    SIZECHECKCMD="$SIZETOOL -A -d $SOURCES",
    SIZEPRINTCMD="$SIZETOOL --mcu=%s -C -d $SOURCES" % mcu,
    PROGNAME="firmware",
    PROGSUFFIX=".elf",
)

env.Append(
    ASFLAGS=["-x", "assembler-with-cpp"],
    CCFLAGS=[
        "-Os", "-Wall", "-ffunction-sections", "-fdata-sections", "-flto",
        "-mmcu=%s" % mcu,
    ],
    CFLAGS=["-std=gnu11", "-fno-fat-lto-objects"],
    # Debian's arduino-core-avr 1.8.7 with gcc-avr 5.4: new.cpp/abi.cpp need gnu++11.
    CXXFLAGS=["-std=gnu++11", "-fno-exceptions", "-fno-threadsafe-statics",
              "-fpermissive", "-fno-rtti"],
    CPPDEFINES=[("F_CPU", "$BOARD_F_CPU"), ("DECIMAL_DIG", "__DECIMAL_DIG__")],
    LINKFLAGS=["-Os", "-mmcu=%s" % mcu, "-Wl,--gc-sections", "-flto", "-fuse-linker-plugin"],
    LIBS=["m"],
    BUILDERS=dict(
        ElfToHex=Builder(
            action=env.VerboseAction(
                " ".join(["$OBJCOPY", "-O", "ihex", "-R", ".eeprom", "$SOURCES", "$TARGET"]),
                "Building $TARGET"),
            suffix=".hex"),
    ),
)
env.Append(ASFLAGS=env.get("CCFLAGS", [])[:])

if not env.get("PIOFRAMEWORK"):
    env.SConscript("frameworks/_bare.py", exports="env")

target_elf = env.BuildProgram()
target_hex = env.ElfToHex(join("$BUILD_DIR", "${PROGNAME}"), target_elf)
env.Depends(target_hex, "checkprogsize")

AlwaysBuild(env.Alias("size", target_elf, env.VerboseAction("$SIZEPRINTCMD", "Calculating size $SOURCE")))

env.Replace(
    UPLOADER="avrdude",
    UPLOADERFLAGS=["-p", mcu, "-C", "/etc/avrdude.conf", "-c", "$UPLOAD_PROTOCOL",
                   "-b", "$UPLOAD_SPEED", "-D", "-P", '"$UPLOAD_PORT"'],
    UPLOADCMD='$UPLOADER $UPLOADERFLAGS -U flash:w:$SOURCES:i',
    UPLOAD_PROTOCOL=board.get("upload.protocol", "arduino"),
    UPLOAD_SPEED=board.get("upload.speed", 115200),
)
upload = env.Alias("upload", target_hex, [
    env.VerboseAction(env.AutodetectUploadPort, "Looking for upload port..."),
    env.VerboseAction("$UPLOADCMD", "Uploading $SOURCE"),
])
AlwaysBuild(upload)

Default([target_hex, env.Alias("buildprog", target_hex)])
