// Runs the Khronos glTF-Validator on one .glb/.gltf file and prints a JSON summary:
//   {"errors": n, "warnings": n, "infos": n, "messages": [{"code", "severity", "message", "pointer"}]}
// Exit status 0 when the file has no errors, 1 when it has, 2 when it cannot be read.
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const file = process.argv[2];
if (!file) {
  console.error('usage: node validate_gltf.mjs FILE.glb');
  process.exit(2);
}
let bytes;
try {
  bytes = new Uint8Array(readFileSync(file));
} catch (e) {
  console.error(`validate_gltf: cannot read ${file}: ${e.message}`);
  process.exit(2);
}
const report = await validator.validateBytes(bytes, { maxIssues: 200 });
const issues = report.issues;
const summary = {
  errors: issues.numErrors,
  warnings: issues.numWarnings,
  infos: issues.numInfos,
  messages: issues.messages.map((m) => ({ code: m.code, severity: m.severity, message: m.message, pointer: m.pointer })),
};
console.log(JSON.stringify(summary));
process.exit(issues.numErrors === 0 ? 0 : 1);
