/* bcryptprimitives.dll for wine 8 (test only; never shipped).
 *
 * Rust's std for Windows imports ProcessPrng from bcryptprimitives.dll, which every Windows 10
 * and later has but wine 8.0 (Debian bookworm) lacks, so no Rust DLL loads there. This stand-in,
 * put next to the test executable, provides ProcessPrng through advapi32's RtlGenRandom
 * (exported as SystemFunction036), which wine implements.
 */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG chunk = length > 0x40000000u ? 0x40000000u : (ULONG)length;
        if (!SystemFunction036(data, chunk)) return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
