// The page's parts without WebGL: the net editor and the morph player over fake viewports, the job
// controller over a JobStream fed by hand, all on a fake `document`.

import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import { Group } from 'three';
import { ApiError } from '../src/api/ApiClient.js';
import { Emitter } from '../src/app/Emitter.js';
import { JobController } from '../src/jobs/JobController.js';
import { MorphPlayer } from '../src/morph/MorphPlayer.js';
import { JobStream } from '../src/stream/JobStream.js';
import { StreamFrameParser } from '../src/stream/StreamFrameParser.js';
import { installFakeDocument } from './support/fakeDom.js';
import { fakeReport, makeEditor } from './support/fakes.js';

let restoreDocument;
beforeEach( () => {

	restoreDocument = installFakeDocument();

} );
afterEach( () => restoreDocument() );

const $ = ( id ) => document.getElementById( id );

describe( 'Emitter', () => {

	it( 'calls every handler of a type with the arguments, in order', () => {

		const calls = [];
		const e = new Emitter().on( 'x', ( a, b ) => calls.push( [ 1, a, b ] ) ).on( 'x', ( a ) => calls.push( [ 2, a ] ) );
		e.emit( 'x', 'p', 'q' );
		e.emit( 'y', 'ignored' );
		expect( calls ).toEqual( [ [ 1, 'p', 'q' ], [ 2, 'p' ] ] );

	} );

} );

describe( 'NetEditor', () => {

	it( 'makes a feature pair and a chain from clicks on A and B, drawing markers and previews', async () => {

		const { editor, views, api } = makeEditor();
		let changes = 0;
		editor.on( 'change', () => changes ++ );
		editor.bindControls();
		views.a.pickHandler( { vertexId: 3 } );
		expect( $( 'pick-hint' ).textContent ).toMatch( /^Vertex 3 on A: now click the matching vertex on B/ );
		expect( views.a.markers ).toEqual( [ { vertex: 3, label: '?3', selected: true } ] );
		views.b.pickHandler( { vertexId: 5 } );
		editor.pick( 'a', { vertexId: 7 } );
		editor.pick( 'b', { vertexId: 8 } );
		expect( editor.net.toJSON() ).toEqual( { features: [ { a: 3, b: 5 }, { a: 7, b: 8 } ], chains: [ [ 0, 1 ] ], options: {} } );
		expect( changes ).toBe( 4 );
		expect( $( 'feature-list' ).children.map( ( li ) => li.textContent ) ).toEqual( [ 'A 3 ↔ B 5 · 1 chain', 'A 7 ↔ B 8 · 1 chain' ] );
		// chain previews: asked once per side, drawn when they arrive
		expect( api.paths ).toEqual( [ [ 'mesh-a', 3, 7 ], [ 'mesh-b', 5, 8 ] ] );
		await editor.previewsSettled();
		expect( views.a.lines.map( ( l ) => l.ids ) ).toEqual( [ [ 3, 7 ] ] );
		expect( views.b.lines.map( ( l ) => l.ids ) ).toEqual( [ [ 5, 8 ] ] );
		expect( views.a.markers.map( ( m ) => m.label ) ).toEqual( [ '0', '1' ] );

	} );

	it( 'removes a chain clicked near its preview', async () => {

		const { editor } = makeEditor();
		for ( const [ a, b ] of [ [ 0, 0 ], [ 4, 4 ] ] ) {

			editor.pick( 'a', { vertexId: a } );
			editor.pick( 'b', { vertexId: b } );

		}

		await editor.previewsSettled();
		editor.setTool( 'remove-chain' );
		editor.pick( 'a', { vertexId: 4 } );
		expect( editor.net.edges() ).toEqual( [] );
		expect( $( 'pick-hint' ).textContent ).toMatch( /^Removed the chain 0–1\. / );

	} );

	it( 'pairs-only mode sets complete_net; a multi-chain finishes', () => {

		const { editor } = makeEditor();
		editor.setMode( 'pairs' );
		expect( editor.net.toJSON().options ).toEqual( { complete_net: true } );
		editor.setMode( 'multi' );
		for ( const v of [ 1, 2, 3 ] ) {

			editor.pick( 'a', { vertexId: v } );
			editor.pick( 'b', { vertexId: v } );

		}

		expect( $( 'finish' ).disabled ).toBe( false );
		editor.finishChain();
		expect( editor.net.toJSON().multichains ).toEqual( [ [ 0, 1, 2 ] ] );
		expect( $( 'finish' ).disabled ).toBe( true );

	} );

	it( 'says what is missing before a decomposition or job', () => {

		const noMesh = makeEditor( { meshes: { a: 'mesh-a' } } );
		expect( noMesh.editor.inputs() ).toBe( null );
		expect( noMesh.report.said.error.map( ( e ) => e.message ) ).toEqual( [ 'Choose or upload both meshes first.' ] );
		const { editor, report } = makeEditor();
		expect( editor.inputs() ).toBe( null );
		expect( report.said.error[ 0 ].message ).toMatch( /^Pick at least one feature pair/ );
		editor.pick( 'a', { vertexId: 1 } );
		editor.pick( 'b', { vertexId: 2 } );
		// One feature and no chain: the server would say "the net has no chains"; the page says what to do.
		expect( editor.inputs() ).toBe( null );
		expect( report.said.error[ 1 ].message ).toMatch( /no chains: add a second feature pair and a chain between them, or use pairs only with at least 3/ );
		editor.pick( 'a', { vertexId: 3 } );
		editor.pick( 'b', { vertexId: 4 } );
		expect( editor.inputs() ).toEqual( { a: 'mesh-a', b: 'mesh-b', net: { features: [ { a: 1, b: 2 }, { a: 3, b: 4 } ], chains: [ [ 0, 1 ] ], options: {} } } );

	} );

	it( 'decomposes, and a mesh change drops the decomposition and that side\'s previews', async () => {

		const { editor, api, report } = makeEditor();
		const d = { patches: [ 0, 1 ], chains: [], warnings: [ 'w' ], ms: 1.25, features: [] };
		api.decompose = ( a, b, net ) => Promise.resolve( { ...d, asked: [ a, b, net.features.length ] } );
		editor._facePatches = () => new Int32Array( 0 ); // painting needs real meshes
		for ( const v of [ 1, 2 ] ) {

			editor.pick( 'a', { vertexId: v } );
			editor.pick( 'b', { vertexId: v } );

		}

		await editor.previewsSettled();
		const got = await editor.decompose();
		expect( got.asked ).toEqual( [ 'mesh-a', 'mesh-b', 2 ] );
		expect( editor.decomposition ).toBe( got );
		expect( report.said.info ).toEqual( [ '2 patches (0 chains) in 1.3 ms. Next: Run.' ] );
		expect( report.said.warn ).toEqual( [ 'w' ] );
		expect( report.said.clears ).toBe( 1 );
		const asked = api.paths.length;
		editor.meshChanged( 'b' );
		expect( editor.decomposition ).toBe( null );
		// B's preview is asked again (of the new mesh), A's is still cached
		expect( api.paths.slice( asked ) ).toEqual( [ [ 'mesh-b', 1, 2 ] ] );
		expect( editor.net.features.length ).toBe( 2 ); // the net itself stays

	} );

	it( 'highlights what an error names until the net is cleared', () => {

		const { editor, views } = makeEditor();
		editor.pick( 'a', { vertexId: 1 } );
		editor.pick( 'b', { vertexId: 2 } );
		editor.showNamed( { feature: 0, patch: - 1 } );
		expect( views.a.markers[ 0 ].highlight ).toBe( true );
		expect( $( 'feature-list' ).children[ 0 ].className ).toBe( 'highlight' );
		editor.clear();
		expect( editor.highlight ).toEqual( { feature: - 1, patch: - 1, chain: null } );
		expect( editor.net.features ).toEqual( [] );

	} );

	it( 'loads a feature file, snapping points to vertices, and gives the ends for tangent handles', () => {

		const { editor, report } = makeEditor();
		editor.load( JSON.stringify( { features: [ { a: [ 2.2, 0, 0 ], b: 6 }, { a: 1, b: 3 } ], chains: [ [ 0, 1 ] ], trajectories: [ { feature: 1, tangent_a: [ 0, 1, 0 ] } ], options: { complete_net: true } } ) );
		expect( editor.net.features ).toEqual( [ { a: 2, b: 6 }, { a: 1, b: 3 } ] );
		expect( $( 'mode' ).querySelector( 'input[value="pairs"]' ).checked ).toBe( true );
		expect( editor.session.mode ).toBe( 'pairs' );
		expect( report.said.info ).toEqual( [ 'Loaded 2 features, 1 chains.' ] );
		expect( editor.trajectories() ).toEqual( [ { feature: 1, tangent_a: [ 0, 1, 0 ] } ] );
		expect( editor.featureEnds() ).toEqual( [
			{ feature: 0, a: [ 2, 0, 0 ], b: [ 6, 0, 0 ], tangent_a: undefined, tangent_b: undefined },
			{ feature: 1, a: [ 1, 0, 0 ], b: [ 3, 0, 0 ], tangent_a: [ 0, 1, 0 ], tangent_b: undefined },
		] );

	} );

} );

// ---- the job controller ---------------------------------------------------------------------

class FakeSocket {

	constructor( url ) {

		this.url = url;

	}

	close() {}

}

/** A player that records the calls the job controller makes. */
function fakePlayer() {

	const calls = [];
	return {
		calls,
		patchCount: 0,
		faceCount: 0,
		easingText: 'smoothstep',
		reset: () => calls.push( [ 'reset' ] ),
		showFrame( frame, decoded ) {

			this.patchCount ++;
			calls.push( [ 'showFrame', frame.patch, decoded ] );

		},
		frame: ( direction ) => calls.push( [ 'frame', direction ] ),
		showResult: ( href, ends ) => calls.push( [ 'showResult', href, ends ] ),
		setDownloadHref: ( href ) => calls.push( [ 'setDownloadHref', href ] ),
	};

}

function makeJobs( { inputs = { a: 'A', b: 'B', net: { features: [ { a: 1, b: 2 } ] } }, jobFields = undefined } = {} ) {

	const report = fakeReport();
	const player = fakePlayer();
	const streams = [];
	const api = {
		submitted: [],
		fields: [],
		submitJob( a, b, net, fields ) {

			api.submitted.push( [ a, b, net ] );
			api.fields.push( fields );
			return Promise.resolve( { id: 'job-1', state: 'queued' } );

		},
		streamUrl: ( id ) => 'ws://x/api/v1/jobs/' + id + '/stream',
		resultGlbUrl: ( id ) => '/api/v1/jobs/' + id + '/result.glb',
		putTrajectories: ( id, body ) => {

			api.put = [ id, body ];
			return Promise.resolve( { id, state: 'done', revision: 1 } );

		},
	};
	const net = { inputs: () => inputs, trajectories: () => [ { feature: 0, tangent_a: [ 1, 0, 0 ] } ], featureEnds: () => [ 'ends' ] };
	const decoder = { decodeAsync: ( payload ) => Promise.resolve( { bytes: payload.length } ) };
	const jobs = new JobController( {
		api, decoder, net, player, report, jobFields,
		viewDirection: () => [ 0, 0, 1 ],
		createStream: ( url ) => {

			const s = new JobStream( url, { WebSocketImpl: FakeSocket } );
			streams.push( s );
			return s;

		},
	} );
	const send = ( event ) => streams[ streams.length - 1 ].handleMessage( JSON.stringify( event ) );
	return { jobs, api, player, report, streams, send };

}

describe( 'JobController', () => {

	it( 'submits the inputs and follows the job: progress, frames, done', async () => {

		const { jobs, api, player, report, streams, send } = makeJobs();
		let submitting = 0;
		jobs.on( 'submitting', () => submitting ++ );
		const job = await jobs.runJob();
		expect( job ).toEqual( { id: 'job-1', state: 'queued' } );
		expect( submitting ).toBe( 1 );
		// Run's own messages, then the old job's quality warning (forget)
		expect( report.said.cleared ).toEqual( [ [ 'job' ], [ 'quality' ] ] );
		expect( api.submitted ).toEqual( [ [ 'A', 'B', { features: [ { a: 1, b: 2 } ] } ] ] );
		expect( player.calls ).toEqual( [ [ 'reset' ] ] );
		expect( streams[ 0 ].url ).toBe( 'ws://x/api/v1/jobs/job-1/stream?follow=true' );
		expect( $( 'cancel-job' ).disabled ).toBe( false );
		expect( $( 'progress-label' ).textContent ).toBe( 'queued' );

		send( { type: 'hello', job: { id: 'job-1', state: 'running' }, follow: true, replay: 0 } );
		expect( jobs.job.state ).toBe( 'running' );
		send( { type: 'progress', stage: 'overlay', progress: 0.5, job_progress: 0.25 } );
		expect( $( 'progress-label' ).textContent ).toBe( 'overlay 50%' );
		expect( $( 'progress-bar' ).style.width ).toBe( '25.0%' );
		for ( const patch of [ 0, 1 ] ) {

			send( { type: 'patch', patch, patches_total: 2, revision: 0, bytes: 27 } );
			streams[ 0 ].handleMessage( StreamFrameParser.encode( { patch, patchesTotal: 2 }, new Uint8Array( 3 ) ).buffer );

		}

		send( { type: 'done', job: { id: 'job-1', state: 'done', revision: 0 } } );
		expect( $( 'cancel-job' ).disabled ).toBe( true );
		expect( $( 'progress-label' ).textContent ).toBe( 'done · decoding patches' );
		await jobs._pendingFrames;
		await new Promise( ( r ) => setTimeout( r, 0 ) );
		expect( $( 'progress-label' ).textContent ).toBe( 'done · 2 patches' );
		expect( player.calls.slice( 1 ) ).toEqual( [
			[ 'showFrame', 0, { bytes: 3 } ],
			[ 'frame', [ 0, 0, 1 ] ], // the first patch only
			[ 'showFrame', 1, { bytes: 3 } ],
			[ 'showResult', '/api/v1/jobs/job-1/result.glb', [ 'ends' ] ],
		] );
		expect( report.said.info ).toEqual( [ 'Morph ready: 0 merged triangles in 2 patches. Play, scrub the timeline or drag the green tangent handles.' ] );
		expect( jobs.events.map( ( e ) => e.type ) ).toEqual( [ 'hello', 'progress', 'patch', 'patch', 'done' ] );

	} );

	it( 'sends the chosen interpolation with the job and shows the quality line after done, warning on a collapse', async () => {

		const fields = { interpolation: 'linear' };
		const { jobs, api, report, send } = makeJobs( { jobFields: () => fields } );
		await jobs.runJob();
		expect( api.fields ).toEqual( [ { interpolation: 'linear' } ] );
		expect( $( 'quality' ).textContent ).toBe( '' );
		const quality = { samples: 17, volume_ratio_min: 0.12, volume_ratio_min_t: 0.5, flipped_faces_max: 34, flipped_faces_max_t: 0.5625 };
		send( { type: 'done', job: { id: 'job-1', state: 'done', revision: 1, stats: { interpolation: { mode: 'linear' }, quality } } } );
		await jobs._pendingFrames;
		await new Promise( ( r ) => setTimeout( r, 0 ) );
		expect( $( 'quality' ).textContent ).toBe( 'volume kept ≥ 12% · 34 flipped triangles' );
		expect( $( 'quality' ).classList.contains( 'warn' ) ).toBe( true );
		expect( $( 'quality' ).title ).toMatch( /^Interpolation: linear\. Measured at 17 times .*lowest at t = 0\.50.*most at t = 0\.56/ );
		expect( report.said.info[ 0 ] ).toMatch( /^Morph ready \(linear\): / );
		expect( report.said.warn ).toEqual( [ 'The morph keeps only 12% of its volume at t = 0.50 and turns 34 triangles over at t = 0.56. Try rigid (when the meshes face different ways) or as-rigid-as-possible under Morph, then Run again.' ] );

		// an as-rigid-as-possible run that keeps its shape: the line, no warning
		fields.interpolation = 'arap';
		fields.pose_scale = false;
		await jobs.runJob();
		expect( api.fields[ 1 ] ).toEqual( { interpolation: 'arap', pose_scale: false } );
		expect( $( 'quality' ).textContent ).toBe( '' ); // the old job's line went with it
		send( { type: 'done', job: { id: 'job-1', state: 'done', revision: 1, stats: { interpolation: { mode: 'arap', keyframes: 17 }, quality: { ...quality, volume_ratio_min: 0.8342, flipped_faces_max: 0 } } } } );
		await jobs._pendingFrames;
		await new Promise( ( r ) => setTimeout( r, 0 ) );
		expect( $( 'quality' ).textContent ).toBe( 'volume kept ≥ 83% · 0 flipped triangles' );
		expect( $( 'quality' ).classList.contains( 'warn' ) ).toBe( false );
		expect( report.said.warn.length ).toBe( 1 );
		expect( report.said.info[ report.said.info.length - 1 ] ).toMatch( /^Morph ready \(as-rigid-as-possible\): / );

	} );

	it( 'does not submit without inputs', async () => {

		const { jobs, api, player } = makeJobs( { inputs: null } );
		let submitting = 0;
		jobs.on( 'submitting', () => submitting ++ );
		expect( await jobs.runJob() ).toBe( null );
		expect( submitting ).toBe( 0 );
		expect( api.submitted ).toEqual( [] );
		expect( player.calls ).toEqual( [] );

	} );

	it( 'reports a failed job with the server\'s error, and a canceled one', async () => {

		const first = makeJobs();
		await first.jobs.runJob();
		first.send( { type: 'failed', job: { id: 'job-1', state: 'failed' }, error: { code: 'routing_failed', message: 'no route for chain 2', details: { chain: 2 } } } );
		expect( first.jobs.job.state ).toBe( 'failed' );
		expect( $( 'progress-label' ).textContent ).toBe( 'failed' );
		const e = first.report.said.error[ 0 ];
		expect( e ).toBeInstanceOf( ApiError );
		expect( [ e.status, e.code, e.message, e.details ] ).toEqual( [ 422, 'routing_failed', 'no route for chain 2', { chain: 2 } ] );

		const second = makeJobs();
		await second.jobs.runJob();
		second.send( { type: 'canceled', job: { id: 'job-1', state: 'canceled' } } );
		expect( $( 'progress-label' ).textContent ).toBe( 'canceled' );
		expect( $( 'cancel-job' ).disabled ).toBe( true );
		expect( second.report.said.info ).toEqual( [ 'Job canceled; its partial morph was dropped.' ] );

	} );

	it( 'sends trajectories after done and takes the new revision from the follow stream', async () => {

		const { jobs, api, player, report, send } = makeJobs();
		expect( await jobs.pushTrajectories() ).toBe( null ); // no finished job yet
		await jobs.runJob();
		send( { type: 'hello', job: { id: 'job-1', state: 'running' }, follow: true, replay: 0 } );
		send( { type: 'done', job: { id: 'job-1', state: 'done', revision: 0 } } );
		const pushed = jobs.pushTrajectories();
		await new Promise( ( r ) => setTimeout( r, 0 ) );
		send( { type: 'revision', revision: 1 } );
		expect( await pushed ).toEqual( { id: 'job-1', state: 'done', revision: 1 } );
		expect( api.put ).toEqual( [ 'job-1', { trajectories: [ { feature: 0, tangent_a: [ 1, 0, 0 ] } ], options: { easing: 'smoothstep' } } ] );
		expect( jobs.trajectoryFramesFrom ).toBe( 'stream' );
		expect( player.calls[ player.calls.length - 1 ] ).toEqual( [ 'setDownloadHref', '/api/v1/jobs/job-1/result.glb?revision=1' ] );
		expect( typeof jobs.lastTrajectoryUpdateMs ).toBe( 'number' );
		expect( report.said.info[ report.said.info.length - 1 ] ).toMatch( /^Trajectories updated \(revision 1, \d+ ms round trip\)\.$/ );

	} );

} );

// ---- the morph player -----------------------------------------------------------------------

describe( 'MorphPlayer', () => {

	function makePlayer( job = null ) {

		const view = {
			canvas: document.createElement( 'canvas' ),
			content: new Group(),
			overlay: new Group(),
			renders: 0,
			fits: [],
			requestRender() {

				view.renders ++;

			},
			fitTo: ( sets, direction ) => view.fits.push( direction ),
		};
		const report = fakeReport();
		const player = new MorphPlayer( { view, api: {}, job: () => job, report } ).bindControls();
		return { player, view, report };

	}

	it( 'turns the controls off for a new job and on with its result', async () => {

		const { player, view } = makePlayer();
		expect( view.content.children ).toEqual( [ player.morph ] );
		expect( view.overlay.children ).toEqual( [ player.handles ] );
		player.reset();
		expect( [ $( 'play' ).disabled, $( 'timeline' ).disabled, $( 'download-glb' ).classList.contains( 'disabled' ) ] ).toEqual( [ true, true, true ] );
		expect( player.playable ).toBe( false );
		$( 'show-handles' ).checked = true;
		player.showResult( '/r.glb', [ { feature: 2, a: [ 0, 0, 0 ], b: [ 1, 0, 0 ] } ] );
		expect( [ $( 'play' ).disabled, $( 'timeline' ).disabled, $( 'download-glb' ).classList.contains( 'disabled' ) ] ).toEqual( [ false, false, false ] );
		expect( $( 'download-glb' ).href ).toBe( '/r.glb' );
		expect( player.handles.features.map( ( f ) => f.feature ) ).toEqual( [ 2 ] );
		expect( view.fits ).toEqual( [ null ] );
		player.setDownloadHref( '/r.glb?revision=1' );
		expect( $( 'download-glb' ).href ).toBe( '/r.glb?revision=1' );

	} );

	it( 'follows the timeline, plays, and passes tangent edits on', async () => {

		const { player } = makePlayer();
		$( 'timeline' ).value = '0.25';
		$( 'timeline' ).dispatch( 'input' );
		expect( player.playback.time ).toBe( 0.25 );
		expect( $( 'time-label' ).textContent ).toBe( 't = 0.25' );
		player.tick( 0 );
		expect( $( 'play' ).textContent ).toBe( 'Play' );
		$( 'play' ).dispatch( 'click' );
		player.tick( 0.1 );
		expect( $( 'play' ).textContent ).toBe( 'Pause' );
		expect( player.playback.time ).toBeGreaterThan( 0.25 );
		const edits = [];
		player.on( 'tangents', ( feature, t ) => edits.push( [ feature, t ] ) );
		player.handles._listeners.forEach( ( fn ) => fn( 3, { tangent_a: [ 1, 0, 0 ], tangent_b: [ 0, 1, 0 ] } ) );
		expect( edits ).toEqual( [ [ 3, { tangent_a: [ 1, 0, 0 ], tangent_b: [ 0, 1, 0 ] } ] ] );

	} );

	it( 'downloads only a finished job', async () => {

		const { player } = makePlayer( { id: 'j', state: 'running' } );
		await expect( player.downloadResult() ).rejects.toThrow( 'No finished job to download.' );

	} );

} );
