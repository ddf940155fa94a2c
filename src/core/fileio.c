#include "fileio.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

ms_status core_afile_open(core_afile* af, const char* path)
{
    memset(af, 0, sizeof *af);
    if (strlen(path) >= sizeof af->path) return ms_error(MS_ERR_IO, "%s: path too long", path);
    strcpy(af->path, path);
    snprintf(af->tmp, sizeof af->tmp, "%s.tmp.%ld", path, (long)getpid());
    af->fp = fopen(af->tmp, "wb");
    if (!af->fp) return ms_error(MS_ERR_IO, "cannot write %s: %s", af->tmp, strerror(errno));
    return MS_OK;
}

ms_status core_afile_commit(core_afile* af)
{
    if (!af->fp) return ms_error(MS_ERR_IO, "%s: file not open", af->path);
    int bad = ferror(af->fp);
    if (fflush(af->fp) != 0) bad = 1;
    if (!bad && fsync(fileno(af->fp)) != 0 && errno != EINVAL) bad = 1;
    if (fclose(af->fp) != 0) bad = 1;
    af->fp = NULL;
    if (bad) {
        int e = errno;
        remove(af->tmp);
        return ms_error(MS_ERR_IO, "writing %s failed: %s", af->path, strerror(e));
    }
    if (rename(af->tmp, af->path) != 0) {
        int e = errno;
        remove(af->tmp);
        return ms_error(MS_ERR_IO, "cannot rename %s to %s: %s", af->tmp, af->path, strerror(e));
    }
    return MS_OK;
}

void core_afile_abort(core_afile* af)
{
    if (af->fp) fclose(af->fp);
    af->fp = NULL;
    if (af->tmp[0]) remove(af->tmp);
}

ms_status core_mkdir_p(const char* dir)
{
    char buf[4096];
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof buf) return ms_error(MS_ERR_IO, "bad directory name '%s'", dir);
    memcpy(buf, dir, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST)
                return ms_error(MS_ERR_IO, "cannot create directory %s: %s", buf, strerror(errno));
            buf[i] = c;
        }
    }
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
        return ms_error(MS_ERR_IO, "%s exists and is not a directory", dir);
    return MS_OK;
}

ms_status core_read_file(const char* path, char** out, size_t* len) { return core_read_file_limit(path, SIZE_MAX, out, len); }

static const char* file_kind(mode_t m)
{
    if (S_ISDIR(m)) return "is a folder, not a file";
    if (S_ISFIFO(m)) return "is a pipe (FIFO), not a regular file";
    if (S_ISCHR(m)) return "is a character device (like /dev/zero), not a regular file";
    if (S_ISBLK(m)) return "is a block device, not a regular file";
    if (S_ISSOCK(m)) return "is a socket, not a regular file";
    return "is not a regular file";
}

static void mib(size_t n, char* buf, size_t cap)
{
    snprintf(buf, cap, "%.4g MiB", (double)n / (1024.0 * 1024.0));
}

// Opened without blocking (a FIFO without a writer would block in open), then fstat: only a
// regular file is read, and never more than max bytes (checked again while reading: the file
// may grow). docs/reliability.md, "Refused input".
ms_status core_read_file_limit(const char* path, size_t max, char** out, size_t* len)
{
    *out = NULL;
    if (len) *len = 0;
    struct stat sb;
    if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) return ms_error(MS_ERR_IO, "%s: is a folder, not a file", path);
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return ms_error(MS_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    char lim[32];
    mib(max, lim, sizeof lim);
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        close(fd);
        return ms_error(MS_ERR_IO, "%s: %s", path, file_kind(sb.st_mode));
    }
    if (max != SIZE_MAX && (uintmax_t)sb.st_size > (uintmax_t)max) {
        char got[32];
        mib((size_t)sb.st_size, got, sizeof got);
        close(fd);
        return ms_error(MS_ERR_IO, "%s: the file is %s, larger than the limit of %s", path, got, lim);
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    FILE* fp = fdopen(fd, "rb");
    if (!fp) { close(fd); return ms_error(MS_ERR_IO, "%s: cannot open: %s", path, strerror(errno)); }
    size_t cap = 65536, n = 0;
    char* buf = malloc(cap);
    if (!buf) { fclose(fp); return ms_error(MS_ERR_NOMEM, "out of memory reading %s", path); }
    for (;;) {
        if (n + 1 >= cap) {
            if (cap > SIZE_MAX / 2) { free(buf); fclose(fp); return ms_error(MS_ERR_NOMEM, "out of memory reading %s", path); }
            char* nb = realloc(buf, cap * 2);
            if (!nb) { free(buf); fclose(fp); return ms_error(MS_ERR_NOMEM, "out of memory reading %s", path); }
            buf = nb; cap *= 2;
        }
        size_t got = fread(buf + n, 1, cap - n - 1, fp);
        n += got;
        if (n > max) {
            free(buf);
            fclose(fp);
            return ms_error(MS_ERR_IO, "%s: the file is larger than the limit of %s", path, lim);
        }
        if (got == 0) break;
    }
    int err = ferror(fp);
    fclose(fp);
    if (err) { free(buf); return ms_error(MS_ERR_IO, "error reading %s", path); }
    buf[n] = '\0';
    *out = buf;
    if (len) *len = n;
    return MS_OK;
}
