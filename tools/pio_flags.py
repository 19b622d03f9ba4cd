#!/usr/bin/env python3
"""Print one option of a platformio.ini env, one word per line.

Usage: tools/pio_flags.py ENV OPTION      e.g.  tools/pio_flags.py uno build_flags

The offline builds (firmware/CMakeLists.txt, tools/build-firmware) take their
flags from here, so platformio.ini stays the one place they are written.
PlatformIO's ${section.option} references are expanded; ';' starts a comment.
"""
import configparser
import pathlib
import re
import sys

INI = pathlib.Path(__file__).resolve().parent.parent / "platformio.ini"
REFERENCE = re.compile(r"\$\{([^}.]+)\.([^}]+)\}")


def read_ini(path=INI):
    parser = configparser.ConfigParser(interpolation=None, inline_comment_prefixes=(";",))
    parser.read(path)
    return parser


def option_words(parser, section, option, depth=0):
    if depth > 8:
        raise SystemExit(f"pio_flags: references nest too deep at [{section}] {option}")
    if not parser.has_option(section, option):
        return []
    words = []
    for word in parser.get(section, option).split():
        match = REFERENCE.fullmatch(word)
        if match:
            words += option_words(parser, match.group(1), match.group(2), depth + 1)
        else:
            words.append(word)
    return words


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    env, option = argv[1], argv[2]
    parser = read_ini()
    section = f"env:{env}"
    if not parser.has_section(section):
        raise SystemExit(f"pio_flags: platformio.ini has no [{section}]")
    print("\n".join(option_words(parser, section, option)))


if __name__ == "__main__":
    main(sys.argv)
