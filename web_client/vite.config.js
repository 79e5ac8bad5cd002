import { defineConfig } from 'vite';

// The page is served by polymorphd at `/`; `npm run dev` proxies the API to a local polymorphd
// (POLYMORPH_URL, default http://127.0.0.1:8080).
const target = process.env.POLYMORPH_URL || 'http://127.0.0.1:8080';

export default defineConfig( {
	base: './',
	build: {
		outDir: 'dist',
		emptyOutDir: true,
		target: 'es2022',
		chunkSizeWarningLimit: 1500,
		assetsInlineLimit: 0,
	},
	worker: { format: 'es' },
	server: {
		proxy: {
			'/api': { target, ws: true, changeOrigin: true },
			'/healthz': target,
		},
	},
	test: {
		include: [ 'tests/**/*.test.js' ],
		environment: 'node',
	},
} );
