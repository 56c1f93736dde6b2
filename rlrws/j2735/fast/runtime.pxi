# The bit writer and reader the generated functions share (pasted at the top of the
# generated module by rlrws.j2735.fast.generate; part of its fingerprint).

from cpython.bytes cimport PyBytes_AS_STRING, PyBytes_FromStringAndSize
from cpython.dict cimport PyDict_GetItem
from cpython.object cimport PyObject
from libc.stdlib cimport free, malloc, realloc
from libc.string cimport memcpy


class Fallback(Exception):
    """The compiled codec does not handle this value or these bytes: use asn1tools."""


# Largest encoding written (a receiver accepts 8192 bytes, MAX_FRAME_BYTES); bigger falls back.
# Each encoding has a buffer of its own (another thread may encode meanwhile), grown from
# FIRST_BUFFER as needed.
cdef enum:
    MAX_ENCODED = 65536
    FIRST_BUFFER = 1024


cdef struct W:
    unsigned char* buf
    Py_ssize_t cap        # bytes allocated
    Py_ssize_t n          # whole bytes written
    unsigned long long acc  # bits not yet written (the low nacc bits)
    int nacc


cdef struct R:
    const unsigned char* data
    Py_ssize_t nbits
    Py_ssize_t pos
    int err               # read past the end: the result is Fallback, whatever was built


cdef int w_room(W* w, Py_ssize_t more) except -1:
    """Make room for `more` bytes after the n written."""
    cdef Py_ssize_t cap = w.cap
    cdef unsigned char* grown
    if w.n + more <= cap:
        return 0
    if w.n + more > MAX_ENCODED:
        raise Fallback
    while cap < w.n + more:
        cap *= 2
    grown = <unsigned char*>realloc(w.buf, cap)
    if grown == NULL:
        raise MemoryError
    w.buf = grown
    w.cap = cap
    return 0


cdef int w_bits(W* w, unsigned long long v, int n) except -1:
    """Append the n low bits of v (v < 2**n), most significant first."""
    if n > 32:
        w_bits(w, v >> 32, n - 32)
        v &= 0xFFFFFFFFULL
        n = 32
    w.acc = (w.acc << n) | v
    w.nacc += n
    while w.nacc >= 8:
        if w.n >= w.cap:
            w_room(w, 1)
        w.nacc -= 8
        w.buf[w.n] = <unsigned char>(w.acc >> w.nacc)
        w.n += 1
    w.acc &= (1ULL << w.nacc) - 1
    return 0


cdef int w_bytes(W* w, const unsigned char* p, Py_ssize_t n) except -1:
    cdef Py_ssize_t i
    if w.nacc == 0:
        w_room(w, n)
        memcpy(w.buf + w.n, p, n)
        w.n += n
        return 0
    for i in range(n):
        w_bits(w, p[i], 8)
    return 0


cdef int w_bit_string(W* w, bytes data, Py_ssize_t n) except -1:
    """The first n bits of data."""
    cdef const unsigned char* p = <const unsigned char*>PyBytes_AS_STRING(data)
    w_bytes(w, p, n >> 3)
    if n & 7:
        w_bits(w, p[n >> 3] >> (8 - (n & 7)), <int>(n & 7))
    return 0


cdef bint bits_past(bytes data, Py_ssize_t n):
    """Whether data has a set bit after its first n."""
    cdef const unsigned char* p = <const unsigned char*>PyBytes_AS_STRING(data)
    cdef Py_ssize_t i, size = len(data)
    if n & 7 and p[n >> 3] & ((1 << (8 - (n & 7))) - 1):
        return True
    for i in range((n + 7) >> 3, size):
        if p[i]:
            return True
    return False


cdef int w_length(W* w, Py_ssize_t n) except -1:
    """An unconstrained length determinant below 16384 (X.691 11.9.3.6-7)."""
    if n < 128:
        w_bits(w, n, 8)
    else:
        w_bits(w, 0x8000 | n, 16)
    return 0


cdef int w_chars7(W* w, bytes text) except -1:
    cdef const unsigned char* p = <const unsigned char*>PyBytes_AS_STRING(text)
    cdef Py_ssize_t i
    for i in range(len(text)):
        w_bits(w, p[i], 7)
    return 0


cdef unsigned long long r_bits(R* r, int n) noexcept:
    """The next n (<= 57) bits as an unsigned number; 0 and r.err set past the end."""
    cdef unsigned long long v = 0
    cdef Py_ssize_t p = r.pos
    cdef int off, take
    if n == 0:
        return 0
    if p + n > r.nbits:
        r.err = 1
        return 0
    while n > 0:
        off = p & 7
        take = 8 - off
        if take > n:
            take = n
        v = (v << take) | ((r.data[p >> 3] >> (8 - off - take)) & ((1 << take) - 1))
        p += take
        n -= take
    r.pos = p
    return v


cdef bytes r_bytes(R* r, Py_ssize_t n):
    cdef Py_ssize_t i
    if n < 0 or r.pos + 8 * n > r.nbits:
        raise Fallback
    cdef bytes out = PyBytes_FromStringAndSize(NULL, n)
    cdef unsigned char* q = <unsigned char*>PyBytes_AS_STRING(out)
    if r.pos & 7 == 0:
        memcpy(q, r.data + (r.pos >> 3), n)
        r.pos += 8 * n
    else:
        for i in range(n):
            q[i] = <unsigned char>r_bits(r, 8)
    return out


cdef bytes r_bit_string(R* r, Py_ssize_t n):
    """n bits as asn1tools gives them: ceil(n / 8) bytes, the last padded with 0 bits."""
    if r.pos + n > r.nbits:
        raise Fallback
    cdef bytes out = r_bytes(r, n >> 3)
    if n & 7 == 0:
        return out
    cdef int rest = <int>(n & 7)
    return out + bytes((<unsigned char>(r_bits(r, rest) << (8 - rest)),))


cdef Py_ssize_t r_length(R* r) except -1:
    """An unconstrained length determinant below 16384; fragments fall back."""
    cdef unsigned long long b = r_bits(r, 8)
    if b < 128:
        return <Py_ssize_t>b
    if b & 0xC0 == 0x80:
        return <Py_ssize_t>(((b & 0x3F) << 8) | r_bits(r, 8))
    raise Fallback


cdef str r_chars7(R* r, Py_ssize_t n):
    cdef Py_ssize_t i
    if r.pos + 7 * n > r.nbits:
        raise Fallback
    cdef bytes out = PyBytes_FromStringAndSize(NULL, n)
    cdef unsigned char* q = <unsigned char*>PyBytes_AS_STRING(out)
    for i in range(n):
        q[i] = <unsigned char>r_bits(r, 7)
    return out.decode("ascii")


ctypedef object (*Decoder)(R*)
ctypedef int (*Encoder)(W*, object) except -1


cdef object run_decoder(object data, Decoder decode):
    if type(data) is not bytes:
        raise Fallback
    cdef R r
    r.data = <const unsigned char*>PyBytes_AS_STRING(data)
    r.nbits = 8 * len(<bytes>data)
    r.pos = 0
    r.err = 0
    value = decode(&r)
    if r.err:
        raise Fallback
    return value


cdef bytes run_encoder(object value, Encoder encode):
    cdef W w
    w.buf = <unsigned char*>malloc(FIRST_BUFFER)
    if w.buf == NULL:
        raise MemoryError
    w.cap = FIRST_BUFFER
    w.n = 0
    w.acc = 0
    w.nacc = 0
    try:
        encode(&w, value)
        if w.nacc:
            w_room(&w, 1)
            w.buf[w.n] = <unsigned char>(w.acc << (8 - w.nacc))
            w.n += 1
        return PyBytes_FromStringAndSize(<char*>w.buf, w.n)
    finally:
        free(w.buf)
