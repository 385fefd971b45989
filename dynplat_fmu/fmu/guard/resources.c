/*
 * resources.c - fmuResourceLocation as pythonfmu needs it.
 */
#include "guard.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

/* ---- resource location ----
 *
 * pythonfmu 0.7 only replaces "%20" by a space and strips "file://", so any other
 * percent-encoded byte, "file:/path" or "file://localhost/path" gave it a folder that does
 * not exist, and it then called a NULL Python object (SIGSEGV in the host). The guard
 * decodes the URI as RFC 8089 defines a local file URI, checks that the folder holds the
 * entry module, and hands pythonfmu a plain absolute path. A path pythonfmu would still
 * rewrite (one containing "%20") is reached through a link in a private folder instead.
 * Hosts that pass NULL or "" (Reference-FMUs issue 342) get the FMU's own resources folder,
 * found from the guard's location (binaries/linux64/ beside resources/).
 */
static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Writes the local path of a file URI into path; returns NULL or why it is not one. */
static const char *uri_to_path(const char *uri, char *path, size_t size)
{
    if (strncasecmp(uri, "file:", 5) != 0) return "is not a file URI (RFC 8089)";
    const char *p = uri + 5;
    if (p[0] == '/' && p[1] == '/') { /* an authority: empty or localhost */
        p += 2;
        const char *end = strchr(p, '/');
        if (!end) return "names no path";
        size_t host = (size_t)(end - p);
        if (host && !(host == 9 && strncasecmp(p, "localhost", 9) == 0))
            return "names another host; only local files can be loaded";
        p = end;
    }
    if (*p != '/') return "has no absolute path";
    size_t n = 0;
    for (; *p && *p != '?' && *p != '#'; p++) {
        char c = *p;
        if (c == '%') {
            int hi = hex_value(p[1]), lo = hi < 0 ? -1 : hex_value(p[2]);
            if (hi < 0 || lo < 0) return "has a '%' that is not followed by two hexadecimal digits";
            c = (char)(hi * 16 + lo);
            if (!c) return "encodes a NUL byte";
            p += 2;
        }
        if (c == '/' && n && path[n - 1] == '/') continue; /* "//" would still read as "file://" */
        if (n + 1 >= size) return "is too long";
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/') n--;
    path[n] = '\0';
    return NULL;
}

void remove_link_dir(char *dir)
{
    if (!dir) return;
    char link[PATH_MAX];
    if (snprintf(link, sizeof link, "%s/fmu", dir) < (int)sizeof link) unlink(link);
    rmdir(dir);
    free(dir);
}

int locate_resources(Wrapper *w, const fmi2CallbackFunctions *host, fmi2String uri)
{
    char path[PATH_MAX], check[PATH_MAX + 32];
    if (!uri || !*uri) {
        if (snprintf(path, sizeof path, "%s/../../resources", guard_directory) >= (int)sizeof path) return 0;
        char resolved[PATH_MAX];
        if (realpath(path, resolved)) snprintf(path, sizeof path, "%s", resolved);
    } else {
        const char *why = uri_to_path(uri, path, sizeof path);
        if (why) {
            char text[PATH_MAX + 256];
            snprintf(text, sizeof text, "fmi2Instantiate: fmuResourceLocation '%.2048s' %s", uri, why);
            host_log(host, w->instance_name, fmi2Error, "logStatusError", text);
            return 0;
        }
    }
    snprintf(check, sizeof check, "%s/slavemodule.txt", path);
    if (access(check, R_OK) != 0) {
        char text[2 * PATH_MAX + 256];
        snprintf(text, sizeof text,
                 "fmi2Instantiate: the resource folder '%.2048s' (fmuResourceLocation '%.1024s') has no readable "
                 "slavemodule.txt: not this FMU's resources folder, or the FMU was not extracted completely",
                 path, uri ? uri : "(NULL)");
        host_log(host, w->instance_name, fmi2Error, "logStatusError", text);
        return 0;
    }
    if (strstr(path, "%20")) {
        char dir[] = "/tmp/dynplat_fmu_XXXXXX", link[64], target[PATH_MAX];
        char *slash = strrchr(path, '/');
        if (!mkdtemp(dir)) return 0;
        w->link_dir = strdup(dir);
        snprintf(target, sizeof target, "%.*s", (int)(slash - path), path); /* the FMU's folder */
        snprintf(link, sizeof link, "%s/fmu", dir);
        if (!w->link_dir || symlink(target, link) != 0) return 0;
        snprintf(path, sizeof path, "%s/resources", link);
    }
    return (w->resource_location = strdup(path)) != NULL;
}

