#include "core/plugin.h"

#include <map>
#include <mutex>

#include <dlfcn.h>

#include "shbake/core/error.h"

namespace shbake::detail {

namespace {

// The folder of the shared object this function is in: libshbake.
std::string libraryFolder() {
    Dl_info info{};
    if (!dladdr(reinterpret_cast<void*>(&libraryFolder), &info) || !info.dli_fname) return ".";
    const std::string self = info.dli_fname;
    const auto slash = self.rfind('/');
    return slash == std::string::npos ? "." : self.substr(0, slash);
}

}  // namespace

void* pluginEntry(const std::string& name, const char* symbol) {
    static std::mutex mutex;
    static std::map<std::string, void*> loaded;  // entry points by plugin name
    const std::lock_guard lock(mutex);
    if (const auto it = loaded.find(name); it != loaded.end()) return it->second;
    const std::string path = libraryFolder() + "/libshbake-" + name + ".so";
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char* why = dlerror();
        throw Error(path, std::string("cannot load shbake's plugin: ") + (why ? why : "unknown error"));
    }
    void* entry = dlsym(handle, symbol);
    if (!entry) throw Error(path, std::string("not shbake's plugin: no ") + symbol);
    return loaded[name] = entry;  // never unloaded: its code may run until exit (static destructors)
}

}  // namespace shbake::detail
