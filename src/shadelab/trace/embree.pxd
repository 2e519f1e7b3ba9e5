# The C declarations of embree.py: the few types and functions of Embree 4's C API that shadelab
# calls, written out here (no Embree headers at build time) and resolved at run time from the
# libembree4 that the embreex wheel ships.
from shadelab.vec cimport vec3

cdef extern from *:
    """
    #include <stddef.h>
    #include <string.h>
    #ifdef _WIN32
    #include <windows.h>
    #define SL_ALIGN16 __declspec(align(16))
    #else
    #include <dlfcn.h>
    #define SL_ALIGN16 __attribute__((aligned(16)))
    #endif

    /* Embree 4's RTCRay and RTCHit (rtcore_ray.h), with room to spare after geomID for the
       instance ids, whose count depends on how the library was built: shadelab reads none. */
    typedef struct SL_ALIGN16 {
        float org_x, org_y, org_z, tnear, dir_x, dir_y, dir_z, time, tfar;
        unsigned int mask, id, flags;
    } sl_rtc_ray;
    typedef struct SL_ALIGN16 {
        float Ng_x, Ng_y, Ng_z, u, v;
        unsigned int primID, geomID;
        unsigned int inst[14];
    } sl_rtc_hit;
    typedef struct SL_ALIGN16 { sl_rtc_ray ray; sl_rtc_hit hit; } sl_rtc_rayhit;

    #define SL_RTC_INVALID_ID 0xFFFFFFFFu
    #define SL_RTC_GEOMETRY_TYPE_TRIANGLE 0
    #define SL_RTC_BUFFER_TYPE_INDEX 0
    #define SL_RTC_BUFFER_TYPE_VERTEX 1
    #define SL_RTC_FORMAT_UINT3 0x5003
    #define SL_RTC_FORMAT_FLOAT3 0x9003
    #define SL_RTC_SCENE_FLAG_ROBUST 4
    #define SL_RTC_BUILD_QUALITY_MEDIUM 1

    typedef void (*sl_rtc_intersect1)(void *scene, sl_rtc_rayhit *rayhit, void *arguments);
    typedef void (*sl_rtc_occluded1)(void *scene, sl_rtc_ray *ray, void *arguments);

    /* What a compiled loop needs to query one committed scene of triangles. */
    typedef struct { void *scene; sl_rtc_intersect1 intersect1; sl_rtc_occluded1 occluded1; } sl_triangles;

    typedef struct {
        void *(*newDevice)(const char *config);
        int (*getDeviceError)(void *device);
        void *(*newScene)(void *device);
        void (*setSceneFlags)(void *scene, int flags);
        void (*setSceneBuildQuality)(void *scene, int quality);
        void (*commitScene)(void *scene);
        void (*releaseScene)(void *scene);
        void *(*newGeometry)(void *device, int type);
        void (*setSharedGeometryBuffer)(void *geometry, int type, unsigned int slot, int format, const void *ptr,
                                        size_t byte_offset, size_t byte_stride, size_t item_count);
        void (*commitGeometry)(void *geometry);
        unsigned int (*attachGeometry)(void *scene, void *geometry);
        void (*releaseGeometry)(void *geometry);
        sl_rtc_intersect1 intersect1;
        sl_rtc_occluded1 occluded1;
    } sl_rtc_api;

    static sl_rtc_api sl_rtc;

    /* Resolve the API from the library at path: NULL, or the name of what could not be had. */
    static const char *sl_rtc_load(const char *path) {
        static const char *names[] = {"rtcNewDevice", "rtcGetDeviceError", "rtcNewScene", "rtcSetSceneFlags",
            "rtcSetSceneBuildQuality", "rtcCommitScene", "rtcReleaseScene", "rtcNewGeometry",
            "rtcSetSharedGeometryBuffer", "rtcCommitGeometry", "rtcAttachGeometry", "rtcReleaseGeometry",
            "rtcIntersect1", "rtcOccluded1"};
        void *found[sizeof(names) / sizeof(names[0])];
        size_t i;
    #ifdef _WIN32
        HMODULE library = LoadLibraryA(path);
        if (!library) return path;
        for (i = 0; i < sizeof(names) / sizeof(names[0]); i++)
            if (!(found[i] = (void *)GetProcAddress(library, names[i]))) return names[i];
    #else
        void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!library) return dlerror();
        for (i = 0; i < sizeof(names) / sizeof(names[0]); i++)
            if (!(found[i] = dlsym(library, names[i]))) return names[i];
    #endif
        memcpy(&sl_rtc, found, sizeof(found));
        return NULL;
    }

    /* A query handle for a committed scene, with the functions the library gave sl_rtc_load. */
    static void sl_triangles_init(sl_triangles *e, void *scene) {
        e->scene = scene; e->intersect1 = sl_rtc.intersect1; e->occluded1 = sl_rtc.occluded1;
    }

    /* The nearest triangle along o + t d, 0 <= t <= t_max: 1 and (t, prim, u, v), or 0. */
    static inline int sl_triangles_hit(const sl_triangles *e, double ox, double oy, double oz, double dx,
                                       double dy, double dz, double t_max, float *t, unsigned int *prim,
                                       float *u, float *v) {
        sl_rtc_rayhit q;
        q.ray.org_x = (float)ox; q.ray.org_y = (float)oy; q.ray.org_z = (float)oz; q.ray.tnear = 0.0f;
        q.ray.dir_x = (float)dx; q.ray.dir_y = (float)dy; q.ray.dir_z = (float)dz; q.ray.time = 0.0f;
        q.ray.tfar = (float)t_max; q.ray.mask = 0xFFFFFFFFu; q.ray.id = 0; q.ray.flags = 0;
        q.hit.geomID = SL_RTC_INVALID_ID; q.hit.primID = SL_RTC_INVALID_ID; q.hit.inst[0] = SL_RTC_INVALID_ID;
        e->intersect1(e->scene, &q, NULL);
        if (q.hit.geomID == SL_RTC_INVALID_ID) return 0;
        *t = q.ray.tfar; *prim = q.hit.primID; *u = q.hit.u; *v = q.hit.v;
        return 1;
    }

    /* Whether any triangle lies on o + t d, 0 <= t <= t_max. */
    static inline int sl_triangles_blocked(const sl_triangles *e, double ox, double oy, double oz, double dx,
                                           double dy, double dz, double t_max) {
        sl_rtc_ray q;
        q.org_x = (float)ox; q.org_y = (float)oy; q.org_z = (float)oz; q.tnear = 0.0f;
        q.dir_x = (float)dx; q.dir_y = (float)dy; q.dir_z = (float)dz; q.time = 0.0f;
        q.tfar = (float)t_max; q.mask = 0xFFFFFFFFu; q.id = 0; q.flags = 0;
        e->occluded1(e->scene, &q, NULL);
        return q.tfar < 0.0f;
    }
    """
    ctypedef struct sl_triangles:
        void *scene
    const char *sl_rtc_load(const char *path)
    void *sl_rtc_new_device "sl_rtc.newDevice"(const char *config)
    int sl_rtc_device_error "sl_rtc.getDeviceError"(void *device)
    void *sl_rtc_new_scene "sl_rtc.newScene"(void *device)
    void sl_rtc_set_scene_flags "sl_rtc.setSceneFlags"(void *scene, int flags)
    void sl_rtc_set_build_quality "sl_rtc.setSceneBuildQuality"(void *scene, int quality)
    void sl_rtc_commit_scene "sl_rtc.commitScene"(void *scene) nogil
    void sl_rtc_release_scene "sl_rtc.releaseScene"(void *scene)
    void *sl_rtc_new_geometry "sl_rtc.newGeometry"(void *device, int type)
    void sl_rtc_set_shared_buffer "sl_rtc.setSharedGeometryBuffer"(void *geometry, int type, unsigned int slot,
                                                                      int format, const void *ptr, size_t offset,
                                                                      size_t stride, size_t count)
    void sl_rtc_commit_geometry "sl_rtc.commitGeometry"(void *geometry)
    unsigned int sl_rtc_attach_geometry "sl_rtc.attachGeometry"(void *scene, void *geometry)
    void sl_rtc_release_geometry "sl_rtc.releaseGeometry"(void *geometry)
    void sl_triangles_init(sl_triangles *e, void *scene)
    int sl_triangles_hit(const sl_triangles *e, double ox, double oy, double oz, double dx, double dy, double dz,
                         double t_max, float *t, unsigned int *prim, float *u, float *v) noexcept nogil
    int sl_triangles_blocked(const sl_triangles *e, double ox, double oy, double oz, double dx, double dy,
                             double dz, double t_max) noexcept nogil
    int SL_RTC_GEOMETRY_TYPE_TRIANGLE, SL_RTC_BUFFER_TYPE_INDEX, SL_RTC_BUFFER_TYPE_VERTEX
    int SL_RTC_FORMAT_UINT3, SL_RTC_FORMAT_FLOAT3, SL_RTC_SCENE_FLAG_ROBUST, SL_RTC_BUILD_QUALITY_MEDIUM

ctypedef (double, long long, double, double) hit_t       # t, prim, b1, b2; a miss: (inf, -1, 0, 0)

cdef class Triangles:
    cdef sl_triangles handle
    cdef object vertices, indices, reference

cdef hit_t triangle_hit(size_t triangles, vec3 o, vec3 d, double t_max) noexcept nogil
cdef bint triangle_blocked(size_t triangles, vec3 o, vec3 d, double t_max) noexcept nogil
