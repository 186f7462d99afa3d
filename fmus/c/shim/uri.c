/* fmus shim: resource URIs and the check of the resources folder they name. The FMU reads its
 * Python from there (pythonfmu imports the module resources/slavemodule.txt names), so a wrong
 * folder is refused at instantiation with a message instead of failing in Python. */
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "uri.h"

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* NULL if pythonfmu reads the local path `path` as given, else why not. */
static const char *misread_by_pythonfmu(const char *path)
{
    /* pythonfmu reads "%20" and "file://" in the path it is given as URI syntax */
    if (strstr(path, "%20") || strstr(path, "file://"))
        return "its path contains \"%20\" or \"file://\", which pythonfmu would misread";
    return NULL;
}

const char *local_path(const char *uri, char *path, size_t size, const char **why)
{
    const char *p = uri;
    size_t n = 0;
    if (strncasecmp(p, "file:", 5) != 0) {
        *why = "it is not a file: URI";
        return NULL;
    }
    p += 5;
    if (p[0] == '/' && p[1] == '/') {   /* an authority: empty or localhost */
        p += 2;
        if (strncasecmp(p, "localhost", 9) == 0 && (p[9] == '/' || p[9] == '\0'))
            p += 9;
        else if (*p != '/') {
            *why = "it names a remote host (only local files are supported)";
            return NULL;
        }
    }
    if (*p != '/') {
        *why = "its path is not absolute";
        return NULL;
    }
    for (; *p; p++) {
        char c = *p;
        if (c == '?' || c == '#') {
            *why = "it has a query or a fragment";
            return NULL;
        }
        if (c == '%') {
            int high = hex_digit(p[1]), low = high < 0 ? -1 : hex_digit(p[2]);
            if (low < 0 || (high == 0 && low == 0)) {
                *why = "it has a malformed percent-encoded octet";
                return NULL;
            }
            c = (char)(high * 16 + low);
            p += 2;
        }
        if (n + 1 >= size) {
            *why = "its path is too long";
            return NULL;
        }
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/')
        n--;
    path[n] = '\0';
    if ((*why = misread_by_pythonfmu(path)) != NULL)
        return NULL;
    return path;
}

const char *resource_folder(const char *location, char *path, size_t size, const char **why)
{
    size_t n = strlen(location);
    if (strncasecmp(location, "file:", 5) == 0)
        return local_path(location, path, size, why);
    if (location[0] != '/') {
        *why = "it is neither an absolute path nor a file: URI";
        return NULL;
    }
    if (n >= size) {
        *why = "its path is too long";
        return NULL;
    }
    memcpy(path, location, n + 1);
    while (n > 1 && path[n - 1] == '/')
        path[--n] = '\0';
    if ((*why = misread_by_pythonfmu(path)) != NULL)
        return NULL;
    return path;
}

const char *resources_problem(const char *argument, const char *location, const char *resources,
                              char *why, size_t why_size)
{
    struct stat info;
    char file[4200];
    if (stat(resources, &info) != 0 || !S_ISDIR(info.st_mode)) {
        snprintf(why, why_size, "%s \"%s\": %s is not a folder", argument, location, resources);
        return why;
    }
    snprintf(file, sizeof file, "%s/slavemodule.txt", resources);
    if (access(file, R_OK) != 0) {
        snprintf(why, why_size, "%s \"%s\": %s has no slavemodule.txt, so it is not this FMU's "
                 "resources folder", argument, location, resources);
        return why;
    }
    return NULL;
}
