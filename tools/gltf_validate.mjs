// Runs the Khronos glTF-Validator (npm gltf-validator, tools/node) on each file given and
// prints one JSON line per file: {"file", "errors", "warnings", "infos", "messages"}, the
// messages being the validator's issues of severity error or warning (code, pointer, message).
// Exit code 0 whatever the verdict: the caller (tests/gltf.rs) judges. `make node-deps` first.
import { readFile } from 'node:fs/promises';
import { createRequire } from 'node:module';

const require = createRequire(new URL('./node/', import.meta.url));
const validator = require('gltf-validator');

for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, { maxIssues: 100 });
  const issues = report.issues;
  console.log(JSON.stringify({
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    messages: issues.messages
      .filter((m) => m.severity <= 1)
      .map((m) => ({ code: m.code, pointer: m.pointer, message: m.message })),
  }));
}
