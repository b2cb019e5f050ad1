#!/usr/bin/env python3
"""Sets or checks the LPC1768 boot ROM checksum of a firmware image.

The boot ROM starts the user program only if the 32-bit sum of the first eight vector
table words (0x00..0x1C) is zero, so word 7 (offset 0x1C) must hold the two's complement
of the sum of words 0..6 (UM10360, "Criterion for Valid User Code").

  lpc_checksum.py --fix-elf image.elf   patch word 7 in the ELF segment loaded at address 0
  lpc_checksum.py --check image.bin     exit 1 unless the eight words sum to 0
"""
import argparse
import struct
import sys


def checksum_word(words):
    return (-sum(words[:7])) & 0xFFFFFFFF


def vector_table_offset(elf):
    """File offset of address 0 in an ELF32 little-endian image (its PT_LOAD segment)."""
    if elf[:4] != b"\x7fELF" or elf[4] != 1 or elf[5] != 1:
        raise ValueError("not a 32-bit little-endian ELF file")
    e_phoff, = struct.unpack_from("<I", elf, 28)
    e_phentsize, e_phnum = struct.unpack_from("<HH", elf, 42)
    for i in range(e_phnum):
        p_type, p_offset, _vaddr, p_paddr, p_filesz = struct.unpack_from(
            "<IIIII", elf, e_phoff + i * e_phentsize)
        if p_type == 1 and p_paddr <= 0 and p_paddr + p_filesz >= 32:
            return p_offset - p_paddr
    raise ValueError("no loadable segment holds the vector table at address 0")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--fix-elf", metavar="ELF")
    group.add_argument("--check", metavar="BIN")
    args = parser.parse_args()
    try:
        if args.fix_elf:
            with open(args.fix_elf, "rb") as f:
                elf = bytearray(f.read())
            offset = vector_table_offset(elf)
            words = list(struct.unpack_from("<8I", elf, offset))
            struct.pack_into("<I", elf, offset + 28, checksum_word(words))
            with open(args.fix_elf, "wb") as f:
                f.write(elf)
            print("vector checksum 0x%08X written to %s" % (checksum_word(words), args.fix_elf))
            return 0
        with open(args.check, "rb") as f:
            image = f.read(32)
        if len(image) < 32:
            print("%s: shorter than the 32-byte vector table" % args.check, file=sys.stderr)
            return 1
        words = struct.unpack("<8I", image)
        total = sum(words) & 0xFFFFFFFF
        if total != 0:
            print("%s: vector words 0..7 sum to 0x%08X, must be 0 (word 7 is 0x%08X, needs "
                  "0x%08X)" % (args.check, total, words[7], checksum_word(words)),
                  file=sys.stderr)
            return 1
        print("%s: vector checksum 0x%08X ok" % (args.check, words[7]))
        return 0
    except (OSError, ValueError) as error:
        print("lpc_checksum: %s" % error, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
