// Helpers shared by the browser suites (web_test.mjs, web_pages_test.mjs, web_fixes_test.mjs).
import net from 'node:net';

// A TCP port free on loopback now (the server is started on it right after).
export function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer().listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

// f()'s first truthy value, polled every 200 ms; throws naming `what` after `seconds`.
export async function eventually(f, what, seconds = 120) {
  const end = Date.now() + seconds * 1000;
  for (;;) {
    const v = await f();
    if (v) return v;
    if (Date.now() > end) throw new Error('timed out waiting for ' + what);
    await new Promise((r) => setTimeout(r, 200));
  }
}
