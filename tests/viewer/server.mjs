// A static file server on 127.0.0.1 for the viewer test: the Lichtblick web
// build, one MCAP log and one layout, with HTTP Range support (Lichtblick's
// remote-file reader reads an MCAP file's summary and chunks by range).

import { createReadStream, promises as fs } from "node:fs";
import { createServer } from "node:http";
import path from "node:path";

const TYPES = {
  ".html": "text/html; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".json": "application/json",
  ".wasm": "application/wasm",
  ".css": "text/css",
  ".png": "image/png",
  ".ico": "image/x-icon",
  ".svg": "image/svg+xml",
  ".ttf": "font/ttf",
  ".woff": "font/woff",
  ".woff2": "font/woff2",
  ".mcap": "application/octet-stream",
};

/// Parses a `Range: bytes=a-b` header against a file of `size` bytes:
/// [start, end] inclusive, or null when it is not one satisfiable range.
export function parseRange(header, size) {
  const m = /^bytes=(\d*)-(\d*)$/.exec(header.trim());
  if (!m || (m[1] === "" && m[2] === "")) {
    return null;
  }
  let start;
  let end;
  if (m[1] === "") {
    start = Math.max(0, size - Number(m[2]));
    end = size - 1;
  } else {
    start = Number(m[1]);
    end = m[2] === "" ? size - 1 : Math.min(Number(m[2]), size - 1);
  }
  return start <= end && start < size ? [start, end] : null;
}

/// Serves `routes`: a map from URL prefix ("/data/", "/layout/", "/") to a
/// directory, or from an exact path to a file. Resolves to the server,
/// listening on a free port of 127.0.0.1; `requests` counts range requests.
export async function serve(routes) {
  const stats = { requests: 0, ranges: 0 };
  const server = createServer(async (req, res) => {
    stats.requests += 1;
    const url = new URL(req.url, "http://127.0.0.1");
    const file = resolve(routes, decodeURIComponent(url.pathname));
    res.setHeader("Access-Control-Allow-Origin", "*");
    res.setHeader("Access-Control-Allow-Headers", "Range");
    res.setHeader("Access-Control-Expose-Headers", "Accept-Ranges, Content-Length, Content-Range");
    if (req.method === "OPTIONS") {
      res.writeHead(204).end();
      return;
    }
    let size;
    try {
      const st = await fs.stat(file ?? "");
      if (!st.isFile()) {
        throw new Error("not a file");
      }
      size = st.size;
    } catch {
      res.writeHead(404, { "Content-Type": "text/plain" }).end("not found");
      return;
    }
    const headers = {
      "Content-Type": TYPES[path.extname(file)] ?? "application/octet-stream",
      "Accept-Ranges": "bytes",
      "Cache-Control": "no-store",
    };
    const range = req.headers.range;
    if (range !== undefined) {
      stats.ranges += 1;
      const r = parseRange(range, size);
      if (!r) {
        res.writeHead(416, { ...headers, "Content-Range": `bytes */${size}` }).end();
        return;
      }
      const [start, end] = r;
      res.writeHead(206, {
        ...headers,
        "Content-Range": `bytes ${start}-${end}/${size}`,
        "Content-Length": String(end - start + 1),
      });
      if (req.method === "HEAD") {
        res.end();
      } else {
        createReadStream(file, { start, end }).pipe(res);
      }
      return;
    }
    res.writeHead(200, { ...headers, "Content-Length": String(size) });
    if (req.method === "HEAD") {
      res.end();
    } else {
      createReadStream(file).pipe(res);
    }
  });
  await new Promise((ok) => server.listen(0, "127.0.0.1", ok));
  server.stats = stats;
  return server;
}

function resolve(routes, pathname) {
  if (Object.hasOwn(routes, pathname) && !pathname.endsWith("/")) {
    return routes[pathname];
  }
  const prefix = Object.keys(routes)
    .filter((p) => p.endsWith("/") && pathname.startsWith(p))
    .sort((a, b) => b.length - a.length)[0];
  if (prefix === undefined) {
    return undefined;
  }
  const rest = pathname.slice(prefix.length) || "index.html";
  const root = routes[prefix];
  const file = path.join(root, rest);
  // Nothing outside the route's directory.
  return file.startsWith(path.resolve(root) + path.sep) ? file : undefined;
}
