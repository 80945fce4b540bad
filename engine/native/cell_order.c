/* Native kernels of the engine: plain C on raw arrays, called through ctypes
 * (engine/native/__init__.py). Built by `pip install` (setup.py, an optional extension: a
 * machine without a compiler gets the torch path, and is told once). No Python or torch
 * headers: the library is a few kilobytes and compiles in about a second. */
#include <stdint.h>
#include <string.h>

/* The stable order of n keys in [0, n_keys) (a counting sort): perm[j] is the index of the
 * j-th key in ascending order, ties in index order, i.e. torch.sort(key, stable=True).indices.
 * `start` is scratch of n_keys + 1 entries. Returns 0, or -1 (perm untouched beyond the
 * counting) when a key is out of range. Two passes over the keys and one over the counts. */
int64_t mpcd_cell_order(const int64_t *key, int64_t n, int64_t n_keys, int64_t *perm, int64_t *start) {
    memset(start, 0, (size_t)(n_keys + 1) * sizeof(int64_t));
    for (int64_t i = 0; i < n; ++i) {
        const int64_t k = key[i];
        if (k < 0 || k >= n_keys) return -1;
        ++start[k + 1];
    }
    for (int64_t c = 0; c < n_keys; ++c) start[c + 1] += start[c];
    for (int64_t i = 0; i < n; ++i) perm[start[key[i]]++] = i;
    return 0;
}
