"""Tests of the IR frames and their CRC-16 checking, pega_core.protocol."""

from __future__ import annotations

import itertools
import struct

import numpy as np
import pytest

from pega.core import protocol
from pega.core.protocol import ACK, BROADCAST, DATA, HELLO, ack, crc16, data, hello, parse


def flip(raw: bytes, bit: int) -> bytes:
    out = bytearray(raw)
    out[bit // 8] ^= 0x80 >> (bit % 8)
    return bytes(out)


def sealed(body: bytes) -> bytes:
    return body + struct.pack(">H", crc16(body))


def data_frames():
    rng = np.random.default_rng(7)
    frames = []
    for n_bits, fitness, has_yours in [(14, 37.25, True), (8, 0.0, False), (7, 100.0, True),
                                       (1, 55.5, False), (30, 12.34, True), (120, 99.99, False)]:
        bits = rng.integers(0, 2, n_bits, dtype=np.uint8)
        frames.append(data(0x0102, 0xA0B0, bits, fitness, has_yours))
    return frames


ALL_FRAMES = [hello(5), hello(0xFFFE), ack(1, 2), ack(0xFFFF, 0)] + data_frames()


# --------------------------------------------------------------------------- CRC


def test_crc16_ccitt_false_check_value():
    # standard check value of CRC-16/CCITT-FALSE
    assert crc16(b"123456789") == 0x29B1
    assert crc16(b"") == 0xFFFF


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("src", [0, 1, 0x1234, 0xFFFE])
def test_hello_round_trip(src):
    f = parse(hello(src))
    assert f is not None
    assert f.kind == HELLO
    assert f.src == src
    assert f.dst == BROADCAST
    assert f.bits is None and f.fitness is None


@pytest.mark.parametrize("src, dst", [(0, 1), (7, 3), (0xFFFF, 0xABCD)])
def test_ack_round_trip(src, dst):
    f = parse(ack(src, dst))
    assert f is not None
    assert (f.kind, f.src, f.dst) == (ACK, src, dst)
    assert f.bits is None and f.fitness is None


def test_hello_and_ack_wire_layout():
    assert hello(0x0102)[:5] == bytes([HELLO, 0x01, 0x02, 0xFF, 0xFF])
    assert ack(0x0102, 0x0304)[:5] == bytes([ACK, 0x01, 0x02, 0x03, 0x04])
    assert len(hello(1)) == len(ack(1, 2)) == 7


@pytest.mark.parametrize("n_bits", [1, 2, 7, 8, 9, 14, 15, 16, 17, 42, 255])
@pytest.mark.parametrize("has_yours", [False, True])
def test_data_round_trip_bits_and_flag(n_bits, has_yours):
    rng = np.random.default_rng(n_bits)
    bits = rng.integers(0, 2, n_bits, dtype=np.uint8)
    raw = data(3, 4, bits, 61.5, has_yours)
    assert len(raw) == 5 + 4 + (n_bits + 7) // 8 + 2
    f = parse(raw)
    assert f is not None
    assert (f.kind, f.src, f.dst) == (DATA, 3, 4)
    assert f.bits is not None and len(f.bits) == n_bits
    assert f.bits.tolist() == bits.tolist()
    assert f.has_yours is has_yours
    assert f.fitness == pytest.approx(61.5, abs=1e-9)


def test_data_all_zero_and_all_one_bits():
    for value in (0, 1):
        bits = np.full(13, value, dtype=np.uint8)
        f = parse(data(1, 2, bits, 50.0, False))
        assert f is not None and f.bits.tolist() == [value] * 13


@pytest.mark.parametrize(
    "fitness", [0.0, 0.01, 12.34, 12.345, 33.333333, 66.666666, 99.99, 99.994, 100.0, 57.891]
)
def test_data_fitness_preserved_to_a_hundredth(fitness):
    f = parse(data(1, 2, np.array([1, 0, 1], dtype=np.uint8), fitness, False))
    assert f is not None
    assert abs(f.fitness - fitness) <= 0.005 + 1e-9, f"{fitness} -> {f.fitness}"
    assert 0.0 <= f.fitness <= 100.0


def test_only_flag_bit_0_means_has_yours():
    for flags, expected in [(0x00, False), (0x01, True), (0x02, False), (0xFE, False), (0xFF, True)]:
        body = struct.pack(">BHHBBH", DATA, 1, 2, flags, 3, 5000) + bytes([0b10100000])
        f = parse(sealed(body))
        assert f is not None
        assert f.has_yours is expected, f"flags {flags:#04x}"


def test_data_wire_layout():
    bits = np.array([1, 0, 1, 1, 0, 0, 1, 1, 1], dtype=np.uint8)
    raw = data(0x0102, 0x0304, bits, 12.34, True)
    assert raw[:5] == bytes([DATA, 0x01, 0x02, 0x03, 0x04])
    assert raw[5] & 1 == 1  # has_yours flag
    assert raw[6] == 9  # n_bits
    assert struct.unpack(">H", raw[7:9])[0] == 1234  # fitness in centi-percent
    assert raw[9:11] == bytes([0b10110011, 0b10000000])  # bits packed MSB first
    assert struct.unpack(">H", raw[-2:])[0] == crc16(raw[:-2])


# --------------------------------------------------------------------------- corruption


@pytest.mark.parametrize("raw", ALL_FRAMES, ids=lambda r: f"kind{r[0]}-{len(r)}B")
def test_every_single_bit_flip_is_rejected(raw):
    assert parse(raw) is not None
    for bit in range(len(raw) * 8):
        assert parse(flip(raw, bit)) is None, f"single flip of bit {bit} accepted"


def test_every_double_bit_flip_of_a_short_data_frame_is_rejected():
    raw = data(1, 2, np.array([1, 0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 0, 1], np.uint8), 42.5, True)
    n = len(raw) * 8
    for i, j in itertools.combinations(range(n), 2):
        assert parse(flip(flip(raw, i), j)) is None, f"double flip of bits {i},{j} accepted"


def test_random_double_bit_flips_of_long_data_frames_are_rejected():
    rng = np.random.default_rng(99)
    for raw in data_frames()[-2:]:
        n = len(raw) * 8
        for _ in range(2500):
            i, j = rng.choice(n, size=2, replace=False)
            assert parse(flip(flip(raw, int(i)), int(j))) is None, f"flips {i},{j} accepted"


@pytest.mark.parametrize("raw", ALL_FRAMES, ids=lambda r: f"kind{r[0]}-{len(r)}B")
def test_truncated_frames_are_rejected(raw):
    for k in range(len(raw)):
        assert parse(raw[:k]) is None, f"prefix of {k}/{len(raw)} bytes accepted"


def test_empty_and_tiny_inputs_are_rejected():
    for raw in (b"", b"\x01", b"\x01\x00\x05\xff\xff", b"\x00" * 6):
        assert parse(raw) is None


@pytest.mark.parametrize("body", [b"", b"\x01", b"\x01\x00\x05", b"\x03\x00\x01\x00"])
def test_too_short_frames_with_a_valid_crc_are_rejected(body):
    """Shorter than a header: None, even though the trailing CRC matches (and no exception)."""
    assert parse(sealed(body)) is None


# --------------------------------------------------------------------------- malformed, CRC valid


def test_fitness_above_100_is_rejected():
    bits = np.array([1, 0, 1], dtype=np.uint8)
    assert parse(data(1, 2, bits, 100.0, False)) is not None
    assert parse(data(1, 2, bits, 100.01, False)) is None
    assert parse(data(1, 2, bits, 250.0, False)) is None
    # hand-built with a valid CRC
    body = struct.pack(">BHHBBH", DATA, 1, 2, 0, 3, 10001) + bytes([0b10100000])
    assert parse(sealed(body)) is None
    body = struct.pack(">BHHBBH", DATA, 1, 2, 0, 3, 0xFFFF) + bytes([0b10100000])
    assert parse(sealed(body)) is None


def test_data_with_wrong_packed_length_is_rejected():
    # n_bits 9 needs 2 packed bytes
    head = struct.pack(">BHHBBH", DATA, 1, 2, 0, 9, 5000)
    assert parse(sealed(head + b"\xff\x80")) is not None
    assert parse(sealed(head + b"\xff")) is None
    assert parse(sealed(head + b"\xff\x80\x00")) is None


def test_unknown_kind_and_oversized_control_frames_are_rejected():
    assert parse(sealed(struct.pack(">BHH", 0, 1, 2))) is None
    assert parse(sealed(struct.pack(">BHH", 9, 1, 2))) is None
    assert parse(sealed(struct.pack(">BHH", HELLO, 1, BROADCAST) + b"\x00")) is None
    assert parse(sealed(struct.pack(">BHH", ACK, 1, 2) + b"\x00\x00")) is None
    assert parse(sealed(struct.pack(">BHH", DATA, 1, 2) + b"\x00\x00\x00")) is None


def test_frame_types_are_distinct():
    assert len({protocol.HELLO, protocol.DATA, protocol.ACK}) == 3


def test_crc16_equals_the_bitwise_definition_on_random_frames():
    """binascii.crc_hqx(data, 0xFFFF) is CRC-16/CCITT-FALSE: checked against the bit-by-bit loop."""
    def bitwise(data: bytes) -> int:
        crc = 0xFFFF
        for byte in data:
            crc ^= byte << 8
            for _ in range(8):
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        return crc

    rng = np.random.default_rng(5)
    for n in (1, 2, 7, 64, 255):
        for _ in range(20):
            data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
            assert crc16(data) == bitwise(data)
