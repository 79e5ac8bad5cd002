// End-to-end test of the web client against a real polymorphd, in headless Debian Chromium.
//
//   POLYMORPH_BIN=../build/release/server/polymorphd npm run e2e
//
// Starts polymorphd on a free port with a temporary data dir, opens the page, uploads spot and
// blub, picks an octahedral feature net by clicking the projected positions of the meshes'
// axis-extreme vertices (loop, multi-chain and single-chain modes), decomposes, chooses the
// as-rigid-as-possible interpolation, runs the job, follows the stream to done (keyframed final
// frames, the quality line), scrubs the timeline (half way the mesh is drawn about as large as at
// the ends, not collapsed), drags a tangent handle, downloads the .glb and validates it, asks for
// suggested pairs (ghosts on both meshes; accepting one adds a pair, Ctrl+Z takes it back). Then, as a person would: reloads the page (meshes, net, mode and the finished
// job come back; the jobs list offers the job), looks from the top and double-clicks to refit
// (no pick; a vertical drag still orbits), replaces mesh A by a torus (a confirm; the net and the
// morph go; no failing chain-preview requests), puts a torus on B too (the genus-1 guidance is
// there before any try; a failed completion gives a short error with details and marks where
// features lack), and checks that messages do not go stale (one feature: what to do; an edit
// drops the error; a failed Run resets the morph label; a junk upload names its file).
// Screenshots go to web_client/test-output/.
//
// Environment: POLYMORPH_BIN (polymorphd), POLYMORPH_CHROMIUM (default: the first of
// /usr/bin/chromium, /usr/bin/chromium-browser), POLYMORPH_E2E_MESH_A / _B (mesh files; default
// the shared spot and blub, else examples/), POLYMORPH_E2E_TIMEOUT (seconds for the job, default
// 300), POLYMORPH_E2E_OUT (screenshot folder, default web_client/test-output),
// POLYMORPH_E2E_DOCS=1 also copies one screenshot of each kind to docs/images/.
//
// Exit codes: 0 all checks passed, 1 a check failed, 77 skipped because there is no Chromium
// (ctest's SKIP_RETURN_CODE). The page is rebuilt first when dist/ is older than its sources.

import { spawn } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const SKIP = 77;
// Sidebar controls do not move: click them at once (a real mouse click at the control) instead of
// waiting for layout to settle over several frames, which is slow under software GL.
const FORCE = { force: true };
const started = Date.now();
const here = dirname( fileURLToPath( import.meta.url ) );
const client = resolve( here, '..' );
const repo = resolve( client, '..' );
const out = resolve( process.env.POLYMORPH_E2E_OUT || join( client, 'test-output' ) );
const shared = process.env.POLYMORPH_SHARED_DATA || resolve( repo, '../shared/data' );
const firstExisting = ( ...paths ) => paths.find( ( p ) => p && existsSync( p ) );
const meshA = firstExisting( process.env.POLYMORPH_E2E_MESH_A, join( shared, 'genus0/small/spot_dec600.obj' ), join( repo, 'examples/spot_dec300.obj' ) );
const meshB = firstExisting( process.env.POLYMORPH_E2E_MESH_B, join( shared, 'genus0/small/blub_dec600.obj' ), join( repo, 'examples/blub_dec300.obj' ) );
const torus = firstExisting( process.env.POLYMORPH_E2E_TORUS, join( shared, 'genus1/small/torus_16x8.obj' ) );
const bin = process.env.POLYMORPH_BIN || resolve( repo, 'build/release/server/polymorphd' );
const chromiumPath = firstExisting( process.env.POLYMORPH_CHROMIUM, '/usr/bin/chromium', '/usr/bin/chromium-browser' );
const jobTimeout = 1000 * Number( process.env.POLYMORPH_E2E_TIMEOUT || 300 );

const results = [];
let failures = 0;
const skipped = [];
function skip( name, why ) {

	skipped.push( name );
	console.log( 'skip ' + name + ' — ' + why );

}
function check( name, ok, detail = '' ) {

	results.push( { name, ok, detail } );
	if ( ! ok ) failures ++;
	console.log( ( ok ? 'ok   ' : 'FAIL ' ) + name + ( detail ? ' — ' + detail : '' ) + `  [${ ( ( Date.now() - started ) / 1000 ).toFixed( 1 ) } s]` );
	return ok;

}

function freePort() {

	return new Promise( ( res, rej ) => {

		const s = createServer();
		s.once( 'error', rej );
		s.listen( 0, '127.0.0.1', () => {

			const { port } = s.address();
			s.close( () => res( port ) );

		} );

	} );

}

async function waitForHealth( url, proc, ms = 30000 ) {

	const end = Date.now() + ms;
	while ( Date.now() < end ) {

		if ( proc.exitCode !== null ) throw new Error( 'e2e: polymorphd exited with code ' + proc.exitCode );
		try {

			const r = await fetch( url + '/healthz' );
			if ( r.ok ) return r.json();

		} catch ( e ) {

			// not up yet
		}

		await new Promise( ( r ) => setTimeout( r, 150 ) );

	}

	throw new Error( 'e2e: polymorphd did not answer /healthz within ' + ms + ' ms' );

}

// Newest modification time of a file or of any file below a folder.
function newest( path ) {

	const st = statSync( path );
	if ( ! st.isDirectory() ) return st.mtimeMs;
	return readdirSync( path ).reduce( ( m, f ) => Math.max( m, newest( join( path, f ) ) ), st.mtimeMs );

}

function ensureBuilt() {

	const index = join( client, 'dist/index.html' );
	const sources = [ 'src', 'index.html', 'vite.config.js', 'package-lock.json' ].map( ( f ) => join( client, f ) ).filter( existsSync );
	if ( existsSync( index ) && statSync( index ).mtimeMs >= Math.max( ...sources.map( newest ) ) ) return Promise.resolve();
	console.log( 'e2e: building web_client/dist (missing or older than src/)' );
	return new Promise( ( res, rej ) => {

		const p = spawn( process.execPath, [ join( client, 'node_modules/vite/bin/vite.js' ), 'build' ], { cwd: client, stdio: 'inherit' } );
		p.on( 'exit', ( code ) => ( code === 0 ? res() : rej( new Error( 'e2e: vite build failed' ) ) ) );

	} );

}

const AXES = [ [ 1, 0, 0 ], [ 0, 1, 0 ], [ - 1, 0, 0 ], [ 0, - 1, 0 ], [ 0, 0, 1 ], [ 0, 0, - 1 ] ];
const NAMES = [ '+x', '+y', '-x', '-y', '+z', '-z' ];

async function main() {

	const external = process.env.POLYMORPH_E2E_URL; // test a running server instead of starting one
	if ( ! chromiumPath ) {

		console.log( 'e2e: SKIPPED — no Chromium (' + ( process.env.POLYMORPH_CHROMIUM || '/usr/bin/chromium' ) + ' does not exist; scripts/deps installs Debian\'s chromium)' );
		process.exit( SKIP );

	}

	if ( ! external && ! existsSync( bin ) ) throw new Error( 'e2e: no polymorphd at ' + bin + ' (set POLYMORPH_BIN)' );
	const need = async ( name ) => {

		try {

			return await import( name );

		} catch ( e ) {

			throw new Error( 'e2e: cannot load npm package ' + name + ' (' + e.code + '): run `npm ci` in web_client first' );

		}

	};
	const { chromium } = await need( 'playwright-core' );
	const validator = ( await need( 'gltf-validator' ) ).default;
	await ensureBuilt();
	mkdirSync( out, { recursive: true } );
	const dataDir = mkdtempSync( join( tmpdir(), 'polymorph-e2e-' ) );
	const port = await freePort();
	const base = external || 'http://127.0.0.1:' + port;
	const server = external ? spawn( process.execPath, [ '-e', 'setTimeout(()=>{},1e9)' ] ) : spawn( bin, [ '--bind', '127.0.0.1', '--port', String( port ), '--data-dir', dataDir, '--static-dir', join( client, 'dist' ) ], { stdio: [ 'ignore', 'pipe', 'pipe' ] } );
	const serverLog = [];
	if ( server.stdout ) server.stdout.on( 'data', ( d ) => serverLog.push( d.toString() ) );
	if ( server.stderr ) server.stderr.on( 'data', ( d ) => serverLog.push( d.toString() ) );
	let browser = null;
	try {

		const health = await waitForHealth( base, server );
		console.log( 'e2e: polymorphd up on ' + base + ' ' + JSON.stringify( health ) );
		// Parts of the engine a polymorphd build lacks are reported by /healthz; their stages are
		// skipped (and said so) rather than failed, so the page is tested as far as the server goes.
		const caps = { path: true, decompose: true, morph: true, trajectories: true, ...( health.engine || {} ) };
		caps.suggest = !! ( health.engine && health.engine.suggest ); // a newer part: absent means no
		browser = await chromium.launch( {
			executablePath: chromiumPath,
			args: [ '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic', '--use-angle=swiftshader', '--enable-unsafe-swiftshader' ],
			headless: true,
		} );
		const context = await browser.newContext( { viewport: { width: 1400, height: 900 }, acceptDownloads: true } );
		const page = await context.newPage();
		const consoleErrors = [];
		page.on( 'console', ( m ) => {

			if ( m.type() === 'error' ) consoleErrors.push( m.text() );

		} );
		page.on( 'pageerror', ( e ) => consoleErrors.push( 'pageerror: ' + e.message ) );
		await page.goto( base + '/' );
		await page.waitForSelector( 'body[data-ready="1"]', { timeout: 30000 } );
		check( 'page loads from polymorphd', true );

		// Upload A and B through the page's file inputs.
		await page.setInputFiles( '#upload-a', meshA );
		await page.waitForFunction( () => window.polymorph.viewA.surface && window.polymorph.mesh.a, null, { timeout: 30000 } );
		await page.setInputFiles( '#upload-b', meshB );
		await page.waitForFunction( () => window.polymorph.viewB.surface && window.polymorph.mesh.b, null, { timeout: 30000 } );
		const info = await page.evaluate( () => [ document.getElementById( 'info-a' ).textContent, document.getElementById( 'info-b' ).textContent ] );
		check( 'both meshes shown with counts and genus', /vertices .* faces .* genus 0/.test( info[ 0 ] ) && /genus 0/.test( info[ 1 ] ), info.join( ' | ' ) );
		const listed = await page.evaluate( () => document.querySelectorAll( '#mesh-a option' ).length - 1 );
		check( 'stored meshes listed', listed >= 2, listed + ' meshes' );

		// The vertex farthest along each axis from each mesh's bounding-box centre.
		const targets = await page.evaluate( ( axes ) => {

			const pick = ( s ) => {

				const c = s.bbox.getCenter( s.center.clone() );
				return axes.map( ( d ) => {

					let best = - 1, bestV = - Infinity;
					for ( let v = 0; v < s.vertexCount; v ++ ) {

						const x = ( s.positions[ 3 * v ] - c.x ) * d[ 0 ] + ( s.positions[ 3 * v + 1 ] - c.y ) * d[ 1 ] + ( s.positions[ 3 * v + 2 ] - c.z ) * d[ 2 ];
						if ( x > bestV ) {

							bestV = x;
							best = v;

						}

					}

					return best;

				} );

			};

			return { a: pick( window.polymorph.viewA.surface ), b: pick( window.polymorph.viewB.surface ) };

		}, AXES );

		// Clicks the projected position of vertex `id` on one side, after looking from `axis`.
		const clickVertex = async ( side, axisIndex, id ) => {

			const pos = await page.evaluate( ( [ side, axis, id ] ) => {

				const app = window.polymorph;
				const view = side === 'a' ? app.viewA : app.viewB;
				view.lookFrom( axis.map( ( x, k ) => x + [ 0.05, 0.08, 0.03 ][ k ] ) );
				view.render( true );
				return view.clickPointForVertex( id );

			}, [ side, AXES[ axisIndex ], id ] );
			if ( ! pos ) throw new Error( 'e2e: vertex ' + id + ' on ' + side.toUpperCase() + ' (' + NAMES[ axisIndex ] + ') is not visible' );
			await page.mouse.click( pos.x, pos.y );

		};

		const choose = async ( axisIndex, newPair ) => {

			await clickVertex( 'a', axisIndex, targets.a[ axisIndex ] );
			if ( newPair ) await clickVertex( 'b', axisIndex, targets.b[ axisIndex ] );

		};

		const setRadio = ( name, value ) => page.locator( 'label', { has: page.locator( `input[name="${ name }"][value="${ value }"]` ) } ).click( { force: true } );
		await page.uncheck( '#link-cameras', FORCE );
		// Equator as a loop: +x, +y, -x, -y, then +x again closes it.
		await setRadio( 'mode', 'loop' );
		for ( const i of [ 0, 1, 2, 3 ] ) await choose( i, true );
		await choose( 0, false );
		// +z -> +x -> -z as a multi-chain.
		await setRadio( 'mode', 'multi' );
		await choose( 4, true );
		await choose( 0, false );
		await choose( 5, true );
		await page.click( '#finish', FORCE );
		// The remaining six edges as single chains.
		await setRadio( 'mode', 'single' );
		for ( const [ i, j ] of [ [ 4, 1 ], [ 4, 2 ], [ 4, 3 ], [ 5, 1 ], [ 5, 2 ], [ 5, 3 ] ] ) {

			await choose( i, false );
			await choose( j, false );

		}

		const net = await page.evaluate( () => window.polymorph.net.toJSON() );
		const featureIds = net.features.map( ( f ) => [ f.a, f.b ] );
		const expected = [ 0, 1, 2, 3, 4, 5 ].map( ( i ) => [ targets.a[ i ], targets.b[ i ] ] );
		check( 'clicks snapped to the intended vertices', JSON.stringify( featureIds ) === JSON.stringify( expected ), JSON.stringify( featureIds ) );
		const edgeCount = ( net.chains || [] ).length + ( net.multichains || [] ).reduce( ( s, m ) => s + m.length - 1, 0 ) + ( net.loops || [] ).reduce( ( s, l ) => s + l.length, 0 );
		check( 'octahedral net: 6 features, 12 chains (loop + multi-chain + chains)', net.features.length === 6 && edgeCount === 12 && ( net.loops || [] ).length === 1 && ( net.multichains || [] ).length === 1, JSON.stringify( { chains: net.chains, multichains: net.multichains, loops: net.loops } ) );
		if ( caps.path ) await page.evaluate( () => window.polymorph.previewsSettled() );
		await page.check( '#link-cameras', FORCE );
		await page.evaluate( () => {

			window.polymorph.viewA.lookFrom( [ 0.6, 0.35, 1 ] );

		} );
		await page.waitForTimeout( 300 );
		const previewLines = await page.evaluate( () => [ window.polymorph.viewA.overlay.children.filter( ( o ) => o.isLine2 ).length, window.polymorph.viewB.overlay.children.filter( ( o ) => o.isLine2 ).length ] );
		if ( caps.path ) check( 'chain previews drawn on both meshes', previewLines[ 0 ] === 12 && previewLines[ 1 ] === 12, previewLines.join( ', ' ) );
		else skip( 'chain previews', 'polymorphd has no path finder' );
		await page.screenshot( { path: join( out, 'picking.png' ) } );
		if ( process.env.POLYMORPH_E2E_STOP_AFTER === 'picking' ) return finish();

		// Save the feature file through the page.
		const [ saved ] = await Promise.all( [ page.waitForEvent( 'download' ), page.click( '#save-features', FORCE ) ] );
		const savedPath = join( out, 'features.json' );
		await saved.saveAs( savedPath );
		const savedJson = JSON.parse( readFileSync( savedPath, 'utf8' ) );
		// The page adds the meshes' names and ids ("meshes"), which it strips before sending a net.
		const { meshes: savedMeshes, ...savedNet } = savedJson;
		const shownMeshes = await page.evaluate( () => ( { a: { id: window.polymorph.mesh.a.id, name: window.polymorph.mesh.a.name }, b: { id: window.polymorph.mesh.b.id, name: window.polymorph.mesh.b.name } } ) );
		check( 'saved feature file equals the net and names its meshes', JSON.stringify( savedNet ) === JSON.stringify( net ) && JSON.stringify( savedMeshes ) === JSON.stringify( shownMeshes ), JSON.stringify( savedMeshes ) );

		if ( ! caps.decompose ) {

			skip( 'decomposition, run, playback, tangents, download', 'polymorphd has no decomposition' );
			return finish();

		}

		// Decompose: patches in matching colours.
		await page.click( '#decompose', FORCE );
		await page.waitForFunction( () => window.polymorph.decomposition || document.querySelector( '#messages .msg.error' ), null, { timeout: 60000 } );
		const dec = await page.evaluate( () => {

			const d = window.polymorph.decomposition;
			const err = document.querySelector( '#messages .msg.error' );
			if ( ! d ) return { error: err ? err.textContent : 'no decomposition' };
			const painted = [ 'a', 'b' ].map( ( s ) => Array.from( d._painted[ s ] ) );
			return { patches: d.patches.length, painted: painted.map( ( p ) => new Set( p.filter( ( x ) => x >= 0 ) ).size ), unpainted: painted.map( ( p ) => p.filter( ( x ) => x < 0 ).length ) };

		} );
		check( 'decomposition: 8 patches, all shown on both meshes', dec.patches === 8 && dec.painted[ 0 ] === 8 && dec.painted[ 1 ] === 8 && dec.unpainted[ 0 ] === 0 && dec.unpainted[ 1 ] === 0, JSON.stringify( dec ) );
		await page.waitForTimeout( 200 );
		await page.screenshot( { path: join( out, 'patches.png' ) } );

		// A bad net shows the server's message: a copy with one chain removed and routing sequential is
		// still valid, so instead ask the server about a feature on a vertex that does not exist.
		const errorsBefore = consoleErrors.length;
		const badMessage = await page.evaluate( async () => {

			const app = window.polymorph;
			try {

				await app.api.decompose( app.mesh.a.id, app.mesh.b.id, { features: [ { a: 999999, b: 0 } ], options: {} } );
				return null;

			} catch ( e ) {

				return { status: e.status, code: e.code, message: e.message };

			}

		} );
		// the browser logs the deliberate 400 as a failed resource load: not a page error
		consoleErrors.splice( errorsBefore, consoleErrors.length - errorsBefore, ...consoleErrors.slice( errorsBefore ).filter( ( m ) => ! /status of 400/.test( m ) ) );
		check( 'a bad feature file gets a 4xx with a message naming the field', badMessage && badMessage.status >= 400 && badMessage.status < 500 && /feature|999999/.test( badMessage.message ), JSON.stringify( badMessage ) );

		if ( ! caps.morph ) {

			skip( 'run, playback, tangents, download', 'polymorphd has no morph pipeline' );
			return finish();

		}

		// The interpolation, chosen in the sidebar as a person would: as-rigid-as-possible.
		await setRadio( 'interpolation', 'linear' );
		await setRadio( 'interpolation', 'arap' );
		const choice = await page.evaluate( () => ( {
			fields: window.polymorph.morphOptions.requestFields(),
			note: document.getElementById( 'interpolation-note' ).textContent,
			tips: [ ...document.querySelectorAll( '#interpolation label' ) ].map( ( l ) => l.title ),
			scale: ! document.getElementById( 'pose-scale' ).disabled,
		} ) );
		check( 'interpolation chosen in the sidebar: as-rigid-as-possible (each choice says what it does on hover; fit scale offered)', choice.fields.interpolation === 'arap' && choice.tips.length === 3 && choice.tips.every( ( t ) => t.length > 40 ) && /rigid/.test( choice.note ) && choice.scale, JSON.stringify( choice.fields ) + ' · ' + choice.note );

		// Run: progress, streamed patches, done.
		const t0 = Date.now();
		await page.click( '#run-job', FORCE );
		await page.waitForFunction( () => {

			const j = window.polymorph.job;
			if ( ! j ) return !! document.querySelector( '#messages .msg.error' ); // refused at submit
			return [ 'done', 'failed', 'canceled' ].includes( j.state ) && ( j.state !== 'done' || ! document.getElementById( 'play' ).disabled );

		}, null, { timeout: jobTimeout, polling: 250 } );
		const job = await page.evaluate( () => ( {
			state: window.polymorph.job ? window.polymorph.job.state : 'not submitted',
			error: window.polymorph.job ? window.polymorph.job.error : document.querySelector( '#messages .msg.error' ).textContent,
			patches: window.polymorph.morph.patches.size,
			faces: window.polymorph.morph.faceCount,
			events: window.polymorph.events.map( ( e ) => e.type ),
			// patches named by the `patch` events (a batched frame names several)
			streamed: [ ...new Set( window.polymorph.events.filter( ( e ) => e.type === 'patch' ).flatMap( ( e ) => e.patches || [ e.patch ] ) ) ].length,
			frames: window.polymorph.events.filter( ( e ) => e.type === 'patch' ).length,
			label: document.getElementById( 'progress-label' ).textContent,
		} ) );
		if ( ! check( 'job done', job.state === 'done', JSON.stringify( { state: job.state, error: job.error, ms: Date.now() - t0 } ) ) ) return finish();
		check( 'every patch streamed and shown', job.patches === 8 && job.streamed === 8, job.patches + ' patches in ' + job.frames + ' frames, ' + job.faces + ' triangles' );
		check( 'progress events with stage names', job.events.includes( 'progress' ) && job.events.includes( 'hello' ), job.events.filter( ( e ) => e !== 'patch' ).slice( 0, 8 ).join( ',' ) + ' … ' + job.label );

		const arap = await page.evaluate( () => {

			const app = window.polymorph;
			const st = app.job.stats || {};
			return { mode: st.interpolation && st.interpolation.mode, keyframed: app.morph.keyframedCount, patches: app.morph.patches.size, quality: document.getElementById( 'quality' ).textContent, volume: st.quality && st.quality.volume_ratio_min, flipped: st.quality && st.quality.flipped_faces_max };

		} );
		check( 'the as-rigid-as-possible job streamed keyframed final frames (format 3) for every patch', arap.mode === 'arap' && arap.patches > 0 && arap.keyframed === arap.patches, JSON.stringify( arap ) );
		check( 'the quality line shows after the job', /^volume kept ≥ \d+% · \d+ flipped triangles?( \([<\d. ]+% of the area\))?$/.test( arap.quality ), arap.quality );

		// Scrub the timeline through the UI and compare frames.
		const scrub = async ( t ) => {

			await page.evaluate( ( t ) => {

				const el = document.getElementById( 'timeline' );
				el.value = String( t );
				el.dispatchEvent( new Event( 'input', { bubbles: true } ) );

			}, t );
			await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );

		};

		// Frames of the morph canvas stay in the page (copying megapixels out is slow); `pixels`
		// returns a handle, `diff` the fraction of pixels whose colour changed clearly.
		const pixels = () => page.evaluate( () => {

			const src = window.polymorph.viewMorph.canvas;
			const c = document.createElement( 'canvas' );
			c.width = src.width;
			c.height = src.height;
			const g = c.getContext( '2d' );
			g.drawImage( src, 0, 0 );
			const snaps = window.__e2eSnaps = window.__e2eSnaps || [];
			snaps.push( g.getImageData( 0, 0, c.width, c.height ).data );
			return snaps.length - 1;

		} );
		const diffs = new Map();
		const diff = ( a, b ) => diffs.get( a + ',' + b );
		const measure = async ( ...pairs ) => {

			const values = await page.evaluate( ( pairs ) => pairs.map( ( [ a, b ] ) => {

				const p = window.__e2eSnaps[ a ], q = window.__e2eSnaps[ b ];
				let n = 0;
				for ( let i = 0; i < p.length; i += 4 ) if ( Math.abs( p[ i ] - q[ i ] ) + Math.abs( p[ i + 1 ] - q[ i + 1 ] ) + Math.abs( p[ i + 2 ] - q[ i + 2 ] ) > 30 ) n ++;
				return n / ( p.length / 4 );

			} ), pairs );
			pairs.forEach( ( [ a, b ], k ) => diffs.set( a + ',' + b, values[ k ] ) );

		};

		await page.uncheck( '#show-handles', FORCE );
		await scrub( 0 );
		const f0 = await pixels();
		await page.screenshot( { path: join( out, 'morph-t0.png' ) } );
		await scrub( 1 );
		const f1 = await pixels();
		await page.screenshot( { path: join( out, 'morph-t1.png' ) } );
		await scrub( 0 );
		const f0again = await pixels();
		await measure( [ f0, f1 ], [ f0, f0again ] );
		const d01 = diff( f0, f1 );
		check( 'canvas differs between t=0 and t=1', d01 > 0.01, ( 100 * d01 ).toFixed( 2 ) + '% of pixels' );
		check( 'scrubbing back to t=0 gives the same frame', diff( f0, f0again ) < 0.001 );
		// Half way the mesh is drawn and not collapsed: its pixels and their box on the morph canvas,
		// against t = 0 and t = 1 (tangent handles hidden), and the box of the geometry at t.
		const drawn = ( t ) => page.evaluate( ( t ) => {

			const app = window.polymorph;
			const src = app.viewMorph.canvas;
			const c = document.createElement( 'canvas' );
			c.width = src.width;
			c.height = src.height;
			const g = c.getContext( '2d' );
			g.drawImage( src, 0, 0 );
			const d = g.getImageData( 0, 0, c.width, c.height ).data;
			const bg = [ 0x18, 0x1b, 0x20 ];
			let n = 0, x0 = Infinity, x1 = - Infinity, y0 = Infinity, y1 = - Infinity;
			for ( let y = 0; y < c.height; y ++ ) for ( let x = 0; x < c.width; x ++ ) {

				const i = 4 * ( y * c.width + x );
				if ( Math.abs( d[ i ] - bg[ 0 ] ) + Math.abs( d[ i + 1 ] - bg[ 1 ] ) + Math.abs( d[ i + 2 ] - bg[ 2 ] ) <= 30 ) continue;
				n ++;
				x0 = Math.min( x0, x );
				x1 = Math.max( x1, x );
				y0 = Math.min( y0, y );
				y1 = Math.max( y1, y );

			}

			const box = app.morph.boxAt( t );
			const size = box.getSize( box.min.clone() ).toArray();
			return { pixels: n / ( c.width * c.height ), w: x1 - x0, h: y1 - y0, size };

		}, t );
		const ext = {};
		for ( const t of [ 0, 1, 0.5 ] ) {

			await scrub( t );
			ext[ t ] = await drawn( t );

		}

		await page.screenshot( { path: join( out, 'morph-arap-t05.png' ) } );
		const ends = Math.min( ext[ 0 ].pixels, ext[ 1 ].pixels );
		const thinnest = ( e ) => Math.min( ...e.size );
		check( 'half way the arap morph is drawn about as large as at the ends (not collapsed)', ext[ 0.5 ].pixels > 0.6 * ends && ext[ 0.5 ].w * ext[ 0.5 ].h > 0.5 * Math.min( ext[ 0 ].w * ext[ 0 ].h, ext[ 1 ].w * ext[ 1 ].h ) && thinnest( ext[ 0.5 ] ) > 0.5 * Math.min( thinnest( ext[ 0 ] ), thinnest( ext[ 1 ] ) ),
			[ 0, 0.5, 1 ].map( ( t ) => 't=' + t + ': ' + ( 100 * ext[ t ].pixels ).toFixed( 1 ) + '% of the canvas, ' + ext[ t ].w + '×' + ext[ t ].h + ' px, box ' + ext[ t ].size.map( ( x ) => x.toFixed( 2 ) ).join( '×' ) ).join( '; ' ) );
		await scrub( 0 );
		await page.check( '#show-handles', FORCE );
		await scrub( 0.5 );
		const fHalf = await pixels();
		// The sidebar shows the Morph section (the interpolation chosen, the quality line).
		await page.evaluate( () => document.getElementById( 'run' ).scrollIntoView() );
		await page.screenshot( { path: join( out, 'morph.png' ) } );
		await page.evaluate( () => document.getElementById( 'sidebar' ).scrollTo( 0, 0 ) );
		await measure( [ fHalf, f0 ], [ fHalf, f1 ] );
		check( 'mid-morph differs from both ends', diff( fHalf, f0 ) > 0.002 && diff( fHalf, f1 ) > 0.002 );

		// Play for a moment: time advances.
		await page.click( '#play', FORCE );
		await page.waitForTimeout( 700 );
		const tPlaying = await page.evaluate( () => window.polymorph.playback.time );
		await page.click( '#play', FORCE );
		check( 'play advances the timeline', tPlaying !== 0.5, 't = ' + tPlaying.toFixed( 3 ) );
		await scrub( 0.5 );

		// Drag a green tangent handle: PUT trajectories, a new revision streams in.
		if ( ! caps.trajectories ) skip( 'tangent drag', 'polymorphd has no trajectory recompute' );
		else await dragTangent();
		await downloadAndValidate();
		if ( caps.suggest ) await suggestPairs();
		else skip( 'Suggest pairs', 'polymorphd has no POST /jobs/suggest (healthz engine.suggest)' );
		await asAPerson( savedPath );
		return finish();

		// ---- what a person does next (the checks of the new user's report) -------------------
		async function asAPerson( savedPath ) {

			const okFails = consoleErrors.length; // from here, refused requests are part of the test
			const dialogs = [];
			page.on( 'dialog', ( d ) => {

				dialogs.push( d.message() );
				d.accept();

			} );
			const pathStatus = [];
			page.on( 'response', ( r ) => {

				if ( /\/meshes\/[^/]+\/path$/.test( new URL( r.url() ).pathname ) ) pathStatus.push( r.status() );

			} );
			const errorsShown = () => page.evaluate( () => [ ...document.querySelectorAll( '#messages .msg.error' ) ].map( ( e ) => e.textContent ) );

			// A failed Run leaves no stale morph label: a net of one chain between two features
			// (its one patch is no disk) after the finished job, whose label said "8 / 8 patches".
			await page.click( '#clear-net', FORCE );
			await page.evaluate( () => {

				for ( const v of [ 0, 1 ] ) {

					window.polymorph.onPick( 'a', { vertexId: v } );
					window.polymorph.onPick( 'b', { vertexId: v } );

				}

			} );
			await page.click( '#run-job', FORCE );
			await page.waitForFunction( () => ! window.polymorph.job || [ 'failed', 'done', 'canceled' ].includes( window.polymorph.job.state ), null, { timeout: 60000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			await page.waitForTimeout( 300 );
			const run = await page.evaluate( () => ( { state: window.polymorph.job && window.polymorph.job.state, label: document.getElementById( 'info-morph' ).textContent, errors: [ ...document.querySelectorAll( '#messages .msg.error' ) ].length } ) );
			check( 'a failed Run says so and leaves no stale "N / N patches" label', run.state === 'failed' && ! /\d+ \/ \d+ patches/.test( run.label ) && run.errors >= 1, JSON.stringify( run ) );

			// The octahedral net again (Load the saved file), and its job once more: the session to keep.
			await page.setInputFiles( '#load-features', savedPath );
			await page.waitForFunction( () => window.polymorph.net.features.length === 6, null, { timeout: 10000 } ).catch( () => {} );
			await page.click( '#run-job', FORCE );
			await page.waitForFunction( () => window.polymorph.job && window.polymorph.job.state === 'done' && ! document.getElementById( 'play' ).disabled, null, { timeout: jobTimeout } ).catch( () => {} );

			// Reload: meshes, net, mode and the finished job come back.
			const state = () => page.evaluate( () => {

				const app = window.polymorph;
				return { a: app.mesh.a && app.mesh.a.id, b: app.mesh.b && app.mesh.b.id, net: JSON.stringify( app.net.toJSON() ), mode: app.session.mode, job: app.job && app.job.id, revision: app.job && app.job.revision, patches: app.morph.patches.size, play: ! document.getElementById( 'play' ).disabled };

			} );
			await setRadio( 'mode', 'multi' );
			const before = await state();
			await page.reload();
			await page.waitForSelector( 'body[data-ready="1"]', { timeout: 30000 } );
			await page.waitForFunction( () => ! document.getElementById( 'play' ).disabled, null, { timeout: 30000 } ).catch( () => {} );
			const after = await state();
			check( 'reload restores the meshes, the net, the picking mode and the finished job', after.a === before.a && after.b === before.b && after.net === before.net && after.mode === 'multi' && after.job === before.job && after.revision === before.revision && after.patches === before.patches && after.play, JSON.stringify( { ...after, net: after.net.length + ' chars' } ) );
			const listed = await page.evaluate( () => [ ...document.querySelectorAll( '#job-list option' ) ].map( ( o ) => o.value ) );
			check( 'the jobs list offers the finished job', listed.includes( before.job ), listed.length - 1 + ' finished jobs listed' );
			await setRadio( 'mode', 'single' );

			// Look straight down, double-click to refit: no pick, and a vertical drag still orbits.
			const features = await page.evaluate( () => window.polymorph.net.features.length );
			await page.evaluate( () => {

				window.polymorph.viewA.lookFrom( [ 0, 1, 0 ] );
				window.polymorph.viewA.render( true );

			} );
			const box = await page.locator( '#view-a canvas' ).boundingBox();
			const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
			await page.mouse.dblclick( cx, cy );
			await page.waitForTimeout( 300 );
			const afterDbl = await page.evaluate( () => ( { features: window.polymorph.net.features.length, pending: window.polymorph.session.pending } ) );
			check( 'a double-click refits without placing a pick', afterDbl.features === features && ! afterDbl.pending, JSON.stringify( afterDbl ) );
			const dir = () => page.evaluate( () => window.polymorph.viewA.viewDirection().toArray() );
			const quat = () => page.evaluate( () => window.polymorph.viewA.camera.quaternion.toArray() );
			const quats = [ await quat() ];
			const dirs = [ await dir() ];
			// Dragging up turns the camera off the pole, down towards the horizon.
			await page.mouse.move( cx - 40, cy + 80 );
			await page.mouse.down();
			for ( let k = 1; k <= 6; k ++ ) {

				await page.mouse.move( cx - 40, cy + 80 - 25 * k );
				dirs.push( await dir() );
				quats.push( await quat() );

			}

			await page.mouse.up();
			const angle = ( p, q ) => Math.acos( Math.max( - 1, Math.min( 1, p[ 0 ] * q[ 0 ] + p[ 1 ] * q[ 1 ] + p[ 2 ] * q[ 2 ] ) ) ) * 180 / Math.PI;
			const steps = dirs.slice( 1 ).map( ( d, k ) => angle( dirs[ k ], d ) );
			const total = angle( dirs[ 0 ], dirs[ dirs.length - 1 ] );
			// How far the camera turned per step (a flip of its roll is a jump even when the direction moves smoothly).
			const turns = quats.slice( 1 ).map( ( q, k ) => 2 * Math.acos( Math.min( 1, Math.abs( q[ 0 ] * quats[ k ][ 0 ] + q[ 1 ] * quats[ k ][ 1 ] + q[ 2 ] * quats[ k ][ 2 ] + q[ 3 ] * quats[ k ][ 3 ] ) ) ) * 180 / Math.PI );
			check( 'a vertical drag orbits after a top view and a refit (moves, no jumps)', total > 15 && steps.every( ( a ) => a > 0.5 && a < 25 ) && turns.every( ( a ) => a < 30 ) && dirs[ dirs.length - 1 ][ 1 ] < dirs[ 0 ][ 1 ] - 0.05, 'total ' + total.toFixed( 1 ) + '°, steps ' + steps.map( ( a ) => a.toFixed( 1 ) ).join( ' ' ) + ', camera turns ' + turns.map( ( a ) => a.toFixed( 1 ) ).join( ' ' ) + ', y ' + dirs[ 0 ][ 1 ].toFixed( 3 ) + ' → ' + dirs[ dirs.length - 1 ][ 1 ].toFixed( 3 ) );
			await page.evaluate( () => window.polymorph.viewA.lookFrom( [ 0.6, 0.35, 1 ] ) );

			if ( ! torus ) {

				skip( 'mesh change, genus 1, stale messages', 'no genus-1 mesh (set POLYMORPH_E2E_TORUS)' );
				return;

			}

			// Replace A by a torus: a confirm, the net and the morph go, no request loop. (The saved
			// net is loaded again first, for a page that did not keep it across the reload.)
			await page.setInputFiles( '#load-features', savedPath );
			await page.waitForFunction( () => window.polymorph.net.features.length === 6, null, { timeout: 10000 } ).catch( () => {} );
			if ( caps.path ) await page.evaluate( () => window.polymorph.previewsSettled() );
			dialogs.length = 0;
			pathStatus.length = 0;
			await page.setInputFiles( '#upload-a', torus );
			await page.waitForFunction( () => window.polymorph.mesh.a && /torus/.test( window.polymorph.mesh.a.name ) && window.polymorph.viewA.surface.vertexCount === window.polymorph.mesh.a.vertices, null, { timeout: 30000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			await page.waitForTimeout( 3000 );
			const changed = await page.evaluate( () => ( {
				features: window.polymorph.net.features.length,
				morph: window.polymorph.morph.patches.size,
				job: window.polymorph.job ? window.polymorph.job.id : null,
				download: ! document.getElementById( 'download-glb' ).classList.contains( 'disabled' ),
				label: document.getElementById( 'info-morph' ).textContent,
				page: document.body.innerText,
			} ) );
			check( 'changing mesh A asks first, then clears the net and drops the old morph', dialogs.length === 1 && /clears the feature net/.test( dialogs[ 0 ] ) && changed.features === 0 && changed.morph === 0 && ! changed.job && ! changed.download && ! /patches/.test( changed.label ), JSON.stringify( { dialogs, ...changed, page: undefined } ) );
			const failing = pathStatus.filter( ( x ) => x >= 400 ).length;
			check( 'no failing chain-preview requests after the mesh change (3 s)', failing === 0, pathStatus.length + ' /path requests, ' + failing + ' failing; errors shown: ' + ( await errorsShown() ).length );
			check( 'a genus mismatch is said when the mesh is chosen', /genus 1.*genus 0|genus 0.*genus 1/.test( changed.page ) && /cannot be morphed/.test( changed.page ), '' );

			// B a torus too: genus-1 guidance before any try.
			await page.setInputFiles( '#upload-b', torus );
			await page.waitForFunction( () => window.polymorph.mesh.b && /torus/.test( window.polymorph.mesh.b.name ) && window.polymorph.viewB.surface.vertexCount === window.polymorph.mesh.b.vertices, null, { timeout: 30000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			await setRadio( 'mode', 'pairs' );
			const guidance = await page.evaluate( () => ( document.getElementById( 'net-guidance' ) || { textContent: '' } ).textContent );
			check( 'genus-1 guidance shown before a try (how many features and where)', /at least 7/.test( guidance ) && /hole/.test( guidance ) && /both|top and the bottom/.test( guidance ), guidance );

			// Too few in pairs only: said without asking the server; a failed completion: short, with details and markers.
			await page.evaluate( () => {

				for ( let v = 0; v < 4; v ++ ) {

					window.polymorph.onPick( 'a', { vertexId: v } );
					window.polymorph.onPick( 'b', { vertexId: v } );

				}

			} );
			await page.click( '#decompose', FORCE );
			await page.waitForTimeout( 300 );
			const few = await errorsShown();
			check( 'pairs only with 4 features on genus 1: says 7 are needed and where', few.length === 1 && /at least 7/.test( few[ 0 ] ) && /hole/.test( few[ 0 ] ), few.join( ' | ' ) );
			await page.evaluate( () => {

				for ( let v = 4; v < 8; v ++ ) {

					window.polymorph.onPick( 'a', { vertexId: v } );
					window.polymorph.onPick( 'b', { vertexId: v } );

				}

			} );
			const staleGone = await errorsShown();
			await page.click( '#decompose', FORCE );
			await page.waitForFunction( () => window.polymorph.decomposition || document.querySelector( '#messages .msg.error' ), null, { timeout: 60000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			await page.waitForTimeout( 200 );
			const failed = await page.evaluate( () => {

				const el = document.querySelector( '#messages .msg.error' );
				return el ? { line: el.firstChild.textContent, details: !! el.querySelector( 'details' ), full: el.querySelector( 'details pre' ) ? el.querySelector( 'details pre' ).textContent : '', gaps: [ ...document.querySelectorAll( '#view-a .feature-label.gap, #view-b .feature-label.gap' ) ].length } : null;

			} );
			await page.screenshot( { path: join( out, 'genus1-completion-failed.png' ) } );
			check( 'an edit drops the stale error', few.length === 1 && staleGone.length === 0, staleGone.join( ' | ' ) );
			check( 'a failed net completion: a short line, the detail one click away, markers where features lack', failed && failed.line.length < 320 && failed.details && failed.full.length > failed.line.length / 2 && failed.gaps === 2, JSON.stringify( failed ) );

			// One feature in chain mode: what to do; the next edit drops the error.
			await page.click( '#clear-net', FORCE );
			await setRadio( 'mode', 'single' );
			await page.evaluate( () => {

				window.polymorph.onPick( 'a', { vertexId: 0 } );
				window.polymorph.onPick( 'b', { vertexId: 0 } );

			} );
			await page.click( '#decompose', FORCE );
			await page.waitForFunction( () => document.querySelector( '#messages .msg.error' ), null, { timeout: 30000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			const one = await errorsShown();
			await page.evaluate( () => {

				window.polymorph.onPick( 'a', { vertexId: 40 } );
				window.polymorph.onPick( 'b', { vertexId: 40 } );

			} );
			const oneAfter = await errorsShown();
			check( 'one feature: says to add a second pair and a chain, or pairs only with 3; gone after the next edit', one.length === 1 && /second feature pair/.test( one[ 0 ] ) && /pairs only/.test( one[ 0 ] ) && oneAfter.length === 0, one.join( ' | ' ) + ' → ' + oneAfter.length + ' errors' );

			// A junk upload names its file.
			await page.setInputFiles( '#upload-b', { name: 'junk-upload.png', mimeType: 'image/png', buffer: Buffer.from( 'this is not a mesh\n' ) } );
			await page.waitForFunction( () => document.querySelector( '#messages .msg.error' ), null, { timeout: 30000 } ).catch( () => {} ); // a page that never gets there fails the checks below
			const junk = await errorsShown();
			check( 'a junk upload names the file', junk.length >= 1 && /junk-upload\.png/.test( junk[ 0 ] ), junk[ 0 ] );
			// The refused requests above are the test's: the browser logs them as failed loads.
			const mine = consoleErrors.splice( okFails );
			consoleErrors.push( ...mine.filter( ( m ) => ! /status of 4\d\d/.test( m ) ) );

		}

		async function dragTangent() {

		const before = await page.evaluate( () => window.polymorph.job.revision );
		const handle = await page.evaluate( () => window.polymorph.handles.handleScreenPosition( 4, 'a' ) );
		const framesBefore = await pixels();
		await page.mouse.move( handle.x, handle.y );
		await page.mouse.down();
		for ( let k = 1; k <= 8; k ++ ) await page.mouse.move( handle.x + 10 * k, handle.y - 6 * k );
		await page.mouse.up();
		await page.waitForFunction( ( rev ) => window.polymorph.job.revision > rev && window.polymorph.lastTrajectoryUpdateMs !== undefined, before, { timeout: 60000 } );
		await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
		const after = await page.evaluate( () => ( { revision: window.polymorph.job.revision, ms: window.polymorph.lastTrajectoryUpdateMs, traj: window.polymorph.net.toJSON().trajectories, from: window.polymorph.trajectoryFramesFrom } ) );
		const framesAfter = await pixels();
		await measure( [ framesBefore, framesAfter ] );
		check( 'tangent drag makes a new revision', after.revision === before + 1 && after.traj && after.traj[ 0 ].feature === 4, 'revision ' + after.revision + ', ' + after.ms.toFixed( 0 ) + ' ms round trip' );
		const revised = await page.evaluate( () => ( { keyframed: window.polymorph.morph.keyframedCount, patches: window.polymorph.morph.patches.size, revisions: [ ...window.polymorph.morph.patches.values() ].map( ( p ) => p.revision ), quality: document.getElementById( 'quality' ).textContent } ) );
		check( 'the re-solved revision is keyframed again, every patch replaced, the quality line kept', revised.keyframed === revised.patches && revised.revisions.every( ( r ) => r === after.revision ) && /^volume kept/.test( revised.quality ), JSON.stringify( { ...revised, revisions: [ ...new Set( revised.revisions ) ] } ) );
		check( 'the new revision came over the open follow stream', after.from === 'stream', 'frames from ' + after.from );
		check( 'the morph changed after the tangent edit', diff( framesBefore, framesAfter ) > 0.001, ( 100 * diff( framesBefore, framesAfter ) ).toFixed( 2 ) + '% of pixels' );
		await page.screenshot( { path: join( out, 'tangent-edit.png' ) } );

		// Easing is baked into the keys of a keyframed morph: choosing another one re-solves it.
		const revBefore = after.revision;
		await page.selectOption( '#easing', 'ease-in-out', FORCE );
		await page.waitForFunction( ( rev ) => window.polymorph.job.revision > rev, revBefore, { timeout: 60000 } ).catch( () => {} ); // a page that never gets there fails the check below
		await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
		const eased = await page.evaluate( () => ( { revision: window.polymorph.job.revision, keyframed: window.polymorph.morph.keyframedCount, patches: window.polymorph.morph.patches.size } ) );
		check( 'an easing change re-solves the keyframed morph (a new revision, keyframed)', eased.revision === revBefore + 1 && eased.keyframed === eased.patches, JSON.stringify( eased ) );
		await page.selectOption( '#easing', 'linear', FORCE );
		await page.waitForFunction( ( rev ) => window.polymorph.job.revision > rev, eased.revision, { timeout: 60000 } ).catch( () => {} );

		}

		async function suggestPairs() {

		// Suggest pairs from the 6 picked: ghosts on both meshes; accept one; Ctrl+Z takes it back.
		const before = await page.evaluate( () => window.polymorph.net.features.length );
		await page.fill( '#suggest-count', '4' );
		await page.click( '#suggest-pairs', FORCE );
		await page.waitForFunction( () => window.polymorph.suggestions.size > 0 || document.querySelector( '#messages .msg.error' ), null, { timeout: 60000 } ).catch( () => {} ); // a page that never gets there fails the checks below
		await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
		const ghosts = await page.evaluate( () => {

			const app = window.polymorph;
			const labels = ( side ) => [ ...document.querySelectorAll( '#view-' + side + ' .feature-label.ghost' ) ];
			const err = document.querySelector( '#messages .msg.error' );
			return {
				size: app.suggestions.size,
				items: app.suggestions.items.map( ( g ) => [ g.a, g.b, g.confidence ] ),
				a: labels( 'a' ).length,
				b: labels( 'b' ).length,
				titles: labels( 'a' ).map( ( l ) => l.title ),
				rows: document.querySelectorAll( '#suggestion-list li' ).length,
				error: err ? err.textContent : null,
			};

		} );
		check( 'Suggest pairs shows numbered ghosts on both meshes, confidence on hover, and lists them', ghosts.size >= 1 && ghosts.size <= 4 && ghosts.a === ghosts.size && ghosts.b === ghosts.size && ghosts.rows === ghosts.size && ghosts.titles.every( ( t ) => /^Suggestion s\d+: .*(confidence \d+%|confidence unknown)/.test( t ) ), JSON.stringify( { ...ghosts, titles: ghosts.titles.slice( 0, 1 ) } ) );
		if ( ! ghosts.size ) return;
		// Look at the first ghost on A (cameras linked: B turns too), so the picture shows one.
		await page.evaluate( () => {

			const app = window.polymorph;
			const s = app.viewA.surface;
			const dir = s.normal( app.suggestions.items[ 0 ].a ).clone().normalize().toArray();
			app.viewA.lookFrom( dir );

		} );
		await page.evaluate( () => new Promise( ( r ) => requestAnimationFrame( () => requestAnimationFrame( r ) ) ) );
		await page.screenshot( { path: join( out, 'suggestions.png' ) } );
		await page.click( '#suggestion-list li:first-child button[title^="Accept"]', FORCE );
		const accepted = await page.evaluate( () => ( { features: window.polymorph.net.toJSON().features, size: window.polymorph.suggestions.size, ghostsA: document.querySelectorAll( '#view-a .feature-label.ghost' ).length } ) );
		const last = accepted.features[ accepted.features.length - 1 ];
		check( 'accepting a ghost adds it as an ordinary feature pair', accepted.features.length === before + 1 && last.a === ghosts.items[ 0 ][ 0 ] && last.b === ghosts.items[ 0 ][ 1 ] && accepted.size === ghosts.size - 1 && accepted.ghostsA === ghosts.size - 1, JSON.stringify( { last, left: accepted.size } ) );
		await page.evaluate( () => document.activeElement && document.activeElement.blur() );
		await page.keyboard.press( 'Control+z' );
		const undone = await page.evaluate( () => ( { features: window.polymorph.net.features.length, size: window.polymorph.suggestions.size } ) );
		check( 'Ctrl+Z takes the accepted pair back (the ghost returns)', undone.features === before && undone.size === ghosts.size, JSON.stringify( undone ) );
		await page.click( '#drop-all-suggestions', FORCE );

		}

		async function downloadAndValidate() {

		// Download the .glb and validate it.
		const [ download ] = await Promise.all( [ page.waitForEvent( 'download' ), page.click( '#download-glb', FORCE ) ] );
		const glbPath = join( out, 'morph.glb' );
		await download.saveAs( glbPath );
		const glb = readFileSync( glbPath );
		const report = await validator.validateBytes( new Uint8Array( glb ) );
		writeFileSync( join( out, 'morph.glb.validation.json' ), JSON.stringify( report, null, 2 ) );
		check( 'downloaded glb is valid glTF (Khronos validator: 0 errors)', glb.subarray( 0, 4 ).toString() === 'glTF' && report.issues.numErrors === 0, glb.length + ' bytes, ' + report.issues.numErrors + ' errors, ' + report.issues.numWarnings + ' warnings' );

		}

		function finish() {

			check( 'no console errors', consoleErrors.length === 0, consoleErrors.slice( 0, 5 ).join( ' | ' ) );
			if ( process.env.POLYMORPH_E2E_DOCS === '1' ) {

				const docs = join( repo, 'docs/images' );
				mkdirSync( docs, { recursive: true } );
				for ( const f of [ 'picking.png', 'patches.png', 'morph.png', 'suggestions.png' ] ) if ( existsSync( join( out, f ) ) ) copyFileSync( join( out, f ), join( docs, 'client-' + f ) );

			}

		}

	} finally {

		if ( browser ) await browser.close();
		server.kill( 'SIGTERM' );
		await new Promise( ( r ) => {

			if ( server.exitCode !== null ) r();
			else server.once( 'exit', r );
			setTimeout( r, 5000 );

		} );
		writeFileSync( join( out, 'polymorphd.log' ), serverLog.join( '' ) );
		rmSync( dataDir, { recursive: true, force: true } );

	}

}

main().then( () => {

	const passed = results.filter( ( r ) => r.ok ).length;
	console.log( `e2e: ${ passed } passed, ${ failures } failed` + ( skipped.length ? `, ${ skipped.length } skipped` : '' ) + ` in ${ ( ( Date.now() - started ) / 1000 ).toFixed( 1 ) } s; screenshots in ${ out }` );
	process.exit( failures ? 1 : 0 );

} ).catch( ( e ) => {

	console.error( e.stack || String( e ) );
	console.log( `e2e: ${ results.filter( ( r ) => r.ok ).length } passed, ${ failures + 1 } failed` );
	process.exit( 1 );

} );
